"""``fpsom reproduce``: the paper's tables and figures regenerated beside its numbers (figures and prose; not science)."""
from .report import (NOT_IN_PAPER, Context, md_table, section_storage, section_path, section_fit_la, section_model, section_optimum, section_unfolding, section_learning, section_firmware, SECTIONS, ticks, reproduce)  # noqa: F401
