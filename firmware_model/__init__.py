"""The chip side of fixedpoint_som: memory-image layouts, the emulated integer
controller and C99 code generation for a table built by :mod:`fixedpoint_som`.
"""
