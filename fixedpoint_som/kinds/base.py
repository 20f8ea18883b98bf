"""The :class:`TableKind` interface every table kind implements (the registry is the package's ``KINDS``)."""
from __future__ import annotations

DEFAULT_KIND = "llm"   # the paper's table: a table file without a ``kind`` field is one


class KindError(ValueError):
    """An unknown table kind, or a kind a command cannot take; ``kind`` and ``choices`` are the facts."""

    def __init__(self, kind, choices=None, what: str | None = None):
        self.kind, self.choices, self.what = kind, tuple(choices or ()), what
        if what:
            msg = f"{what} takes only {', '.join(self.choices)} tables, not {kind!r}"
        else:
            msg = f"unknown table kind {kind!r}; choose {', '.join(self.choices)}"
        super().__init__(msg)


class TableKind:
    """One table kind: every member a consumer needs, each calling the one function of the stage that owns it.

    Attributes: ``name``, ``label`` (its legend in plots), ``summary``; ``uses_r_A`` (the kind stores r_A-bit numbers);
    ``uses_r_w_storage`` (the positions are stored, not only the input format); ``has_search``
    (its lookup has a winner search that ``--search`` chooses); ``entry`` ("neuron" or
    "vertex": what N counts); ``kind_column`` (its result rows carry a ``kind`` column: every
    kind but the paper's table, whose rows predate kinds); ``pareto_grid`` (the optimiser's grid
    of configurations for the Pareto plot: n, r_w, r_theta, r_A values); ``chip_mapping`` (how a neuron
    chip holds the table, one line: ``fpsom chip`` and ``sweep --chip`` take only such kinds) or None, and
    then ``no_chip`` (the one-line reason it has none).
    """

    name: str
    label: str
    summary: str
    uses_r_A: bool
    uses_r_w_storage: bool
    has_search: bool
    entry: str
    kind_column: bool
    pareto_grid: dict
    chip_mapping: str | None
    no_chip: str | None

    def __repr__(self):
        return f"<table kind {self.name}>"

    # ---------------------------------------------------------------- table: build, store
    def entries(self, n) -> int:
        """Stored entries (neurons or vertices) of lattice/grid ``n``."""
        raise NotImplementedError

    def bits_per_entry(self, r_w, r_theta, r_A):
        raise NotImplementedError

    def storage_bits(self, n, r_w, r_theta, r_A):
        """(5.1) or its counterpart, bits (``n`` a lattice, an int or a real)."""
        raise NotImplementedError

    def image_bytes(self, n, r_w, r_theta, r_A) -> int:
        """The optimiser's flash bytes: the bitpacked/32 image, (5.1)'s bits rounded up to 32-bit words."""
        from fixedpoint_som.table import packed_bytes
        return packed_bytes(self.storage_bits(n, r_w, r_theta, r_A), 32)

    def memory_bytes(self, n) -> int:
        """Estimated peak bytes of building the table on ``n`` (the guard checks it before allocating)."""
        raise NotImplementedError

    def build_float(self, ws, n):
        """The unquantised table of this kind on ``n``."""
        raise NotImplementedError

    def quantise(self, ft, r_w: int, r_theta: int, r_A: int):
        raise NotImplementedError

    def build(self, ws, n, r_w: int, r_theta: int, r_A: int):
        """The integer table of this kind on lattice/grid ``n`` at the given resolutions."""
        return self.quantise(self.build_float(ws, n), r_w, r_theta, r_A)

    # ---------------------------------------------------------------- lookup
    def lookup_codes(self, table, xq, search: str = "auto"):
        """Integer lookup of raw position codes (M, 3): joint codes (M, 3) int64 and status (M,) uint8."""
        raise NotImplementedError

    def lookup(self, table, x, search: str = "auto"):
        """Joint angles (rad) of positions x (M, 3) m, and the status per point."""
        raise NotImplementedError

    def position_step(self, table) -> float:
        """The finest position step (m) the integer lookup resolves: a position code, or coarser where the
        kind's arithmetic rounds the input further (a vertex kind's cell fraction, 2^-F of a cell)."""
        return float(table.fmt.positions[0].scale)

    def float_lookup(self, ft, x):
        """The float reference: the unquantised table's answer (rad) at x (M, 3) m."""
        raise NotImplementedError

    # ---------------------------------------------------------------- measure, certify
    def errors(self, table, points, true_theta, search: str = "auto"):
        """Per-point Cartesian (m) and joint (rad) errors of an integer or an unquantised table."""
        raise NotImplementedError

    def evaluate(self, table, ts=None, n_random=None, seed=None, search: str = "auto", bound: bool = False,
                 progress=None) -> dict:
        """Error statistics under the protocol (:mod:`fixedpoint_som.measure`); ``bound``: with e_bound_mm;
        ``progress(1)`` after each stage (:func:`fixedpoint_som.measure.evaluate_steps` of them)."""
        raise NotImplementedError

    def certify(self, table, gap=None, progress=None, joint: bool = True):
        """The certified bounds over the whole cube (:class:`fixedpoint_som.certify.Certificate`); ``joint`` False:
        without the joint bound's own refinement (the same Cartesian bound; what the optimiser needs)."""
        raise NotImplementedError

    def certificate_report(self, table, cert, cells: bool = False, worst: int = 10):
        raise NotImplementedError

    def code_errors(self, table, codes):
        """The exact worst error (m) over the sensor positions of each position code (C.1)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- sweep, optimum
    def store_context(self) -> dict:
        """What besides the workspace and the protocol the kind's sweep rows depend on (a results store context's
        fields; fixedpoint_som.sweep.kinds.kind_context): none for a registered kind."""
        return {}

    def sweep_into_store(self, store, ws, configs, n_random, seed, progress=None, **executor):
        """Compute every configuration not yet in ``store``; {"ctx_key", "total", "skipped", "computed"}."""
        raise NotImplementedError

    def optimise(self, ws, budget_bytes=None, tolerance_mm=None, n_random: int = 100_000, seed: int = 0,
                 model=None, quick_model: bool = False, progress=None, max_bytes=None) -> dict:
        """The kind's best table for a flash budget or a tolerance: {"kind", "model", "best", "met", "rows"}.

        ``max_bytes`` (a tolerance): tables with more image bytes are neither measured nor certified where the
        search can tell before (the result is the same whenever its table has at most ``max_bytes``; ``best``
        None otherwise)."""
        raise NotImplementedError

    def tolerance_floor(self, ws, tolerance_mm, n_random: int = 100_000, seed: int = 0, model=None,
                        quick_model: bool = False):
        """(model, bytes): the fitted optimiser model and the image bytes of its cheapest proposal for
        ``tolerance_mm`` (the order :func:`fixedpoint_som.optimum.kinds.choose_kind` tries the kinds in)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- reporting
    def describe_build(self, table, label) -> str:
        """What ``fpsom build`` says of a table it wrote on ``-n label`` (after ``wrote FILE: ``)."""
        raise NotImplementedError
