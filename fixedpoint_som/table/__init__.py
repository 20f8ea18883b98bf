"""The (w, Theta, A) table: its formats, the float and the fixed-point table, (5.1) storage, file I/O."""
from .core import (GAIN_MARGIN, THETA_PAD, parse_shape, TableFormat, FloatTable, lattice_centres, converged_entries, build_converged, FixedTable, max_offset, accumulator_bits, quantise_table, build_table, FloatView, FixedView, MAX_BUCKETS, axis_buckets, fixed_view, quantise_entries, table_records)  # noqa: F401
from .storage import (ELEMENTS_PER_NEURON, storage_bits, storage_elements, word_packed_bytes, PAPER_TABLE_5A, si_bytes, table_5a)  # noqa: F401
from .fileformat import (FILE_MAGIC, FILE_VERSION, TableFileError, table_metadata, table_bytes, save_table, load_table)  # noqa: F401
