"""The (w, Theta, A) table: its formats, the float and the fixed-point table, (5.1) storage, file I/O."""
from .core import (GAIN_MARGIN, THETA_PAD, ShapeError, parse_shape, TableFormat, FloatTable,  # noqa: F401
                   lattice_centres, converged_entries, build_converged, built_table_bytes, FixedTable, max_offset, accumulator_bits,
                   quantise_table, build_table, FloatView, FixedView, record_dtype, MAX_BUCKETS, axis_buckets, fixed_view,
                   quantise_entries, table_records, record_width, entry_ranges, cell_reach, BLOCKED_KEYS, blocked_record, blocked_flags)
from .storage import (ELEMENTS_PER_NEURON, bits_per_neuron, storage_bits, neurons, storage_elements,  # noqa: F401
                      word_packed_bytes, packed_bytes, PAPER_TABLE_5A, si_bytes, table_5a)
from .fileformat import (FILE_MAGIC, FILE_VERSION, TableFileError, table_metadata, table_bytes,  # noqa: F401
                         save_table, load_table, table_info, table_digest, certificate_of)
