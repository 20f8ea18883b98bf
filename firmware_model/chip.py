"""The neural-chip memory table: a parallel neuron chip holding (w, Theta, A), bit-exact, with cycles and capacity.

The paper (section 6) names the sequential winner search (2.1) as the method's time
overhead and says it "can be parallelized ... by neural chips which model each neuron by
a separate hardware unit".  This module emulates such a chip beside the microcontroller
of :mod:`firmware_model.controller`: it takes the same :class:`fixedpoint_som.table.FixedTable`
and the same memory image (:mod:`firmware_model.memory`), and answers a query with the
same integer (4.1).

The model
---------
``N`` neuron units, ``units_per_chip`` of them per chip (chips are daisy-chained: one
chain, ``chips = ceil(N / units_per_chip)``).  Each unit c has its own memory of
``components_per_unit`` components of ``component_bits`` bits:

* components ``0 .. L-1``: the *distance components* of its prototype, one per axis
  (``L = 3``).  A position code wider than a component is carried by **capping r_w**:
  the component holds the top ``component_bits`` bits of the r_w-bit code,
  ``w_c,a >> (r_w - component_bits)``; the query is broadcast capped the same way.
  (Several components per axis would not do: the chips add per-component differences
  with equal weight, and the sum of byte-wise |differences| of a 16-bit code is not a
  monotone function of |x - w| -- 0x0100 and 0x00FF differ by 1, byte-wise by 256.)
* components ``L ..``: the *payload*, neuron c's fields (w_c, Theta_c, A_c) at the
  table's formats, bit-packed exactly as the ``bitpacked`` flash image holds neuron c:
  ``B = 3 r_w + 3 r_theta + 9 r_A`` bits = (5.1) / N, in ``ceil(B / 8)`` bytes.  The
  payload of unit c *is* bits ``[c B, (c + 1) B)`` of :func:`firmware_model.memory.build_image`
  (checked by :meth:`ChipTable.check_image`).  The full-width w_c of the payload feeds (4.1);
  only the capped copy takes part in the distance.

A lookup, phase by phase:

1. **broadcast** the query's ``L`` capped components to every unit;
2. **distance**: every unit computes its distance to the query at the same time,
   squared Euclidean ``sum (q_a - w_a)^2``, L1 ``sum |q_a - w_a|`` or L-sup ``max |q_a - w_a|``
   over the capped components (integers, exact);
3. **winner-take-all**: the unit with the smallest distance; **ties go to the lowest unit
   index** (the position in the chain).  On the NeuroMem chips the search-and-sort returns
   the smallest distance and, among equal distances, the smallest category; the model
   loads category = unit index + 1, which is the same rule while N <= 32 766 (15-bit
   categories); beyond that the chips' categories repeat and a tie between two units with
   equal categories is not resolved by the hardware (NM500 manual, note to NID) -- a limit
   of the real chip that the model states rather than emulates;
4. **read-out** of the winner's payload (Theta_c, A_c and the full-width w_c);
5. **(4.1)** in one shared integer unit, :func:`fixedpoint_som.lookup.linear_int` (the
   lookup stage's one home of the equation): d = x - w_c, Theta_c + A_c d, round half up,
   saturate.  The query's full r_w-bit code is clamped into range first, as in the lookup.

With squared Euclidean distance and components at least r_w bits wide the winner is the
integer lookup's (2.1) and every output is bit for bit ``fpsom lookup --raw``.  With L1 or
L-sup, or capped components, the winner is that distance's exact nearest capped
prototype; the error this costs is measured by :func:`evaluate_chip` under the protocol.

Cycles (per phase, :class:`ChipSpec`)
-------------------------------------
``nm500`` -- nepes NM500 (NeuroMem), *NM500 User's Manual* v1.6.3, 2019-04-18:
576 neurons per chip, 256 components of 8 bits per neuron, daisy-chainable, distance
L1 or L-sup (GCR bit 7), 15-bit category, 24-bit neuron identifier NID (section 2.1);
register latencies (section 2.2): Write COMP 1 cycle, Write LCOMP 3, Read DIST 18,
Read CAT 19 (when not identified), Read NID 1; typical latencies (section 9.2): learn a
vector L + 3 + 18, best match L + 3 + 37, top-K L + 3 + 37 K, save/restore N neurons
4 + 260 N cycles; 35 MHz single chip, 18 MHz multi-chip (8.3 and 16.2 us for a best
match at L = 256); recognition time independent of the number of neurons (section 1.1);
idle power 3.3 mW (section 9; no energy per operation is given).
Model: broadcast L + 3 (the datasheet's term), distance 0 (each Write COMP updates
every unit's DIST as the components arrive), winner 37 (Read DIST + Read CAT), read-out
1 + P (Read NID, then P payload components at one cycle each -- an *estimate*: the chip
has no addressed read of one neuron in normal mode; a real system reads Theta, A from a
host copy indexed by NID), (4.1) 15 (shared unit, *estimate*).

``cm1k`` -- CogniMem CM1K, *CM1K Hardware User's Manual* v2.5.0, 2013-03-20, and the
product page (general-vision.com/cm1k): 1024 neurons, 256-byte neuron memory, 15-bit
category, L1 or L-sup; the same register latencies as the NM500 (section 7.1); best
match = Read DIST (18) + Read CAT (19) = 37 cycles after the broadcast (section 3.5.3.4;
issue 12 quotes 36 -- the manual's table gives 37, used here); 27 MHz (issue 12's figure).
Same phase model as the NM500.

``ideal`` -- not a product: unlimited units per chip and components as wide as r_w,
squared Euclidean distance, the query broadcast in 1 cycle, every unit's distance in 1
cycle, a binary winner tree of ceil(log2 N) one-cycle stages, the payload read in 1 cycle,
(4.1) 15 cycles; 100 MHz (an assumed clock).  All *modelled*.

Learning step (Kohonen update (2.2) of the winner and its neighbours, K units)
------------------------------------------------------------------------------
The NeuroMem learning primitive (Write CAT after a broadcast, L + 3 + 18 cycles) commits
a *new* neuron or shrinks influence fields (RCE); it cannot move a prototype.  A Kohonen
step therefore is: a best match (L + 3 + 37), then, in save-and-restore mode (Write NSR
1, Write RESETCHAIN 1), a walk along the chain to the neighbours (Read CAT moves to the
next neuron: 1 cycle per unit skipped) and per updated unit Read COMP x L, Write
INDEXCOMP, Write COMP x L, Write CAT (2 L + 2), then Write NSR back (1).  The figure is
the *worst case*, the winner's neighbourhood at the end of the chain (N - K units
skipped); the host's arithmetic of (2.2) is not counted.  The ideal chip: a best match,
the winner's index broadcast back (1) and every unit's own update in 3 cycles (subtract,
multiply, add) in parallel.  The output update (2.4) is not counted on either.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from fixedpoint_som.kinds import KINDS
from fixedpoint_som.lookup import csr_index, linear_int, raw_codes, winner_metric
from fixedpoint_som.table import bits_per_neuron

from .errors import ParameterError
from .memory import build_image, field_widths

DISTANCES = ("l2", "l1", "linf")
DISTANCE_NAMES = {"l2": "squared Euclidean", "l1": "L1", "linf": "L-sup"}
_DCODE = {"l2": 0, "l1": 1, "linf": 2}
def linear_cycles(joints: int = 3) -> int:
    """Cycles of (4.1) in the shared unit for J joints: 3 subtractions, 3 J MACs, J round/shift/saturate."""
    return 3 + 4 * int(joints)
KOHONEN_NEIGHBOURS = 27     # the winner and its 26 lattice neighbours (max-norm radius 1)


@dataclass(frozen=True)
class ChipSpec:
    """One chip type: capacity, component width, distances, clock and the cycle formula of each phase.

    ``units_per_chip`` / ``component_bits`` / ``components_per_unit`` None mean unlimited
    (component width = the table's r_w).  ``kind`` 'neuromem' or 'ideal' selects the
    phase formulas (module docstring).  Clocks in Hz; ``multi_chip_clock_hz`` applies when
    more than one chip is chained.
    """

    name: str
    kind: str
    units_per_chip: int | None
    component_bits: int | None
    components_per_unit: int | None
    distances: tuple
    clock_hz: float
    multi_chip_clock_hz: float
    source: str

    # -- capacity -----------------------------------------------------------------------------
    def chips(self, N: int) -> int:
        """Chips needed for N units (one daisy chain)."""
        return 1 if self.units_per_chip is None else -(-int(N) // self.units_per_chip)

    def clock(self, N: int) -> float:
        """The clock (Hz) of a chain of N units."""
        return self.clock_hz if self.chips(N) <= 1 else self.multi_chip_clock_hz

    def width(self, r_w: int) -> int:
        """Bits of a distance component for an r_w-bit position code (r_w capped to the component)."""
        return int(r_w) if self.component_bits is None else min(int(r_w), self.component_bits)

    # -- cycles per phase -----------------------------------------------------------------------
    def broadcast_cycles(self, L: int) -> int:
        """Broadcast of L components: NeuroMem L + 3 (Write COMP each, Write LCOMP); ideal 1."""
        self._check_L(L)
        return L + 3 if self.kind == "neuromem" else 1

    def distance_cycles(self, L: int) -> int:
        """Distance after the broadcast: NeuroMem 0 (updated per component during it); ideal 1."""
        return 0 if self.kind == "neuromem" else 1

    def winner_cycles(self, N: int, K: int = 1) -> int:
        """Winner-take-all of the K best: NeuroMem 37 K (Read DIST 18 + Read CAT 19 each); ideal K ceil(log2 N)."""
        if K < 1:
            raise ValueError("K must be at least 1")
        if self.kind == "neuromem":
            return 37 * K
        return K * max(1, math.ceil(math.log2(max(2, int(N)))))

    def readout_cycles(self, payload_components: int) -> int:
        """Read-out of the winner's payload: NeuroMem 1 + P (Read NID, P components; estimate); ideal 1."""
        return 1 + int(payload_components) if self.kind == "neuromem" else 1

    def best_match_cycles(self, L: int, N: int = 1) -> int:
        """Broadcast + distance + winner: the datasheet's "best match" (NeuroMem L + 3 + 37)."""
        return self.broadcast_cycles(L) + self.distance_cycles(L) + self.winner_cycles(N)

    def top_k_cycles(self, L: int, K: int, N: int = 1) -> int:
        """The K best units in order (NeuroMem L + 3 + 37 K)."""
        return self.broadcast_cycles(L) + self.distance_cycles(L) + self.winner_cycles(N, K)

    def learn_vector_cycles(self, L: int) -> int:
        """The NeuroMem learning primitive (commit a neuron, RCE): L + 3 + 18.  Not a Kohonen step."""
        if self.kind != "neuromem":
            raise ValueError(f"{self.name} has no committing learning primitive")
        return self.broadcast_cycles(L) + 18

    def lookup_cycles(self, L: int, N: int, payload_components: int, joints: int = 3) -> int:
        """One lookup: best match + read-out + (4.1) in the shared unit."""
        return self.best_match_cycles(L, N) + self.readout_cycles(payload_components) + linear_cycles(joints)

    def kohonen_step_cycles(self, L: int, N: int, K: int = KOHONEN_NEIGHBOURS) -> int:
        """A Kohonen step (2.2) on K units (module docstring); NeuroMem: worst case over the winner's place."""
        K = max(1, min(int(K), int(N)))
        if self.kind == "neuromem":
            return self.best_match_cycles(L, N) + 2 + (int(N) - K) + K * (2 * L + 2) + 1
        return self.best_match_cycles(L, N) + 1 + 3

    def _check_L(self, L: int):
        if L < 1 or (self.components_per_unit is not None and L > self.components_per_unit):
            raise ParameterError(f"{self.name}: a vector of {L} components does not fit "
                                 f"{self.components_per_unit} components per neuron", "components")


NM500 = ChipSpec("nm500", "neuromem", 576, 8, 256, ("l1", "linf"), 35e6, 18e6,
                 "nepes NM500 User's Manual v1.6.3 (2019-04-18), sections 1.1, 2.1, 2.2, 9, 9.2")
CM1K = ChipSpec("cm1k", "neuromem", 1024, 8, 256, ("l1", "linf"), 27e6, 27e6,
                "CogniMem CM1K Hardware User's Manual v2.5.0 (2013-03-20), sections 3.5.3.4, 7.1; "
                "general-vision.com/cm1k")
IDEAL = ChipSpec("ideal", "ideal", None, None, None, DISTANCES, 100e6, 100e6,
                 "modelled (no product): unlimited units and component width, log2 N winner tree")
PRESETS = {"nm500": NM500, "cm1k": CM1K, "ideal": IDEAL}
CHIP_KINDS = tuple(k.name for k in KINDS.values() if k.chip_mapping)   # the kinds a neuron chip holds (TableKind.chip_mapping)


def preset(name: str) -> ChipSpec:
    """The chip preset ``name`` (nm500, cm1k, ideal)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError(f"unknown chip preset {name!r}; choose {', '.join(PRESETS)}", "preset") from None


def check_distance(spec, distance: str | None) -> str:
    """The distance a chip (a :class:`ChipSpec` or preset name) uses: ``distance``, or the chip's default.

    Raises :class:`ParameterError` for an unknown distance or one the chip does not compute.
    """
    spec = preset(spec) if isinstance(spec, str) else spec
    distance = distance or default_distance(spec)
    if distance not in DISTANCES:
        raise ParameterError(f"unknown distance {distance!r}; choose {', '.join(DISTANCES)}", "distance")
    if distance not in spec.distances:
        raise ParameterError(f"{spec.name} computes {' or '.join(DISTANCE_NAMES[d] for d in spec.distances)} "
                             f"distances only, not {DISTANCE_NAMES[distance]}", "distance")
    return distance


def default_distance(spec: ChipSpec) -> str:
    """The first distance the chip offers (nm500, cm1k: l1; ideal: l2)."""
    return spec.distances[0] if "l2" not in spec.distances else "l2"


# -- kernels (private; the public API below validates) ----------------------------------------

@njit(cache=True, parallel=True)
def _winners(qc, ix, mode, out):
    """Winner-take-all of every capped query ``qc`` (M, 3): the lookup's exact ring search
    (:func:`fixedpoint_som.lookup.winner_metric`) with the chip's distance ``mode`` (0 squared l2,
    1 l1, 2 linf) over the capped components; ties to the lowest unit index."""
    for m in prange(qc.shape[0]):
        out[m] = winner_metric(qc[m, 0], qc[m, 1], qc[m, 2], ix, mode)


@njit(cache=True, parallel=True)
def _answer(xq, win, w, theta, A, shifts, tmax, code_max, out, status):
    """Steps 2-5 with the chip's winner: the shared (4.1) unit on the winner's read-out payload."""
    for m in prange(xq.shape[0]):
        clamped = False
        x = np.empty(3, dtype=np.int64)
        for a in range(3):
            v = xq[m, a]
            if v < 0:
                v = np.int64(0)
                clamped = True
            elif v > code_max:
                v = code_max
                clamped = True
            x[a] = v
        c = win[m]
        d0 = x[0] - w[c, 0]
        d1 = x[1] - w[c, 1]
        d2 = x[2] - w[c, 2]
        sat = False
        for i in range(theta.shape[1]):
            t, s = linear_int(theta[c, i], A[c, i, 0], A[c, i, 1], A[c, i, 2], d0, d1, d2, shifts[i], tmax[i])
            out[m, i] = t
            sat = sat or s
        status[m] = (1 if clamped else 0) | (2 if sat else 0)


# -- the chip holding a table --------------------------------------------------------------------

class ChipTable:
    """A table loaded into a chip: every unit's memory, the query path, cycles and capacity.

    ``table`` a :class:`fixedpoint_som.table.FixedTable`, ``spec`` a :class:`ChipSpec` (or a
    preset name), ``distance`` one of the chip's distances (default :func:`default_distance`).
    Refuses a distance the chip does not compute, a table whose unit memory does not fit
    ``components_per_unit``, and l2 on components wider than 30 bits (int64 distances).
    """

    def __init__(self, table, spec, distance: str | None = None):
        spec = preset(spec) if isinstance(spec, str) else spec
        distance = check_distance(spec, distance)
        f = table.fmt
        self.table, self.spec, self.distance = table, spec, distance
        self.N = table.N
        self.r_w, self.r_theta, self.r_A = f.r_w, f.r_theta, f.r_A
        self.width = spec.width(f.r_w)                   # bits of a distance component
        if distance == "l2" and self.width > 30:
            raise ParameterError("squared Euclidean distances of components wider than 30 bits do not fit int64",
                                 "distance")
        self.cap_shift = f.r_w - self.width              # r_w capped: the top `width` bits of each code
        self.L = 3
        self.joints = len(f.joints)
        self.field_bits = bits_per_neuron(f.r_w, f.r_theta, f.r_A, self.joints)   # (5.1) / N
        self.payload_components = -(-self.field_bits // 8)
        used = self.L + self.payload_components
        if spec.components_per_unit is not None and used > spec.components_per_unit:
            raise ParameterError(f"{spec.name}: a unit needs {used} components ({self.L} distance + "
                                 f"{self.payload_components} payload bytes of {self.field_bits} bits) but holds "
                                 f"{spec.components_per_unit}", "table")
        self.components_used = used
        # every unit's memory: distance components and the payload bytes (the bitpacked image's slice)
        self.distance_components = np.ascontiguousarray(np.asarray(table.w, dtype=np.int64) >> self.cap_shift)
        self.payload = _payload_bytes(table, self.field_bits)
        self._read = _decode_payload(self.payload, f.r_w, f.r_theta, f.r_A, self.joints)
        self._index = None

    @property
    def same_winner(self) -> bool:
        """The chip's winner is the table's (l2 on full-width components: the nearest prototype, ties low)."""
        return self.distance == "l2" and self.cap_shift == 0

    def bound_reason(self) -> str | None:
        """Why the table's certificate does not bound this chip's answers (None: it does)."""
        if self.same_winner:
            return None
        how = f"{self.distance} distance" + (f" on {self.width}-bit components" if self.cap_shift else "")
        return (f"the certificate bounds the nearest-prototype (l2, {self.r_w}-bit) winner; this chip's {how} "
                f"picks other winners")

    # -- capacity ------------------------------------------------------------------------------
    @property
    def chips(self) -> int:
        return self.spec.chips(self.N)

    @property
    def unit_memory_bits(self) -> int:
        """Bits a unit's memory holds of this table: L distance components + the payload bytes."""
        return self.L * self.width + 8 * self.payload_components

    def check_image(self) -> None:
        """Per-unit bits = (5.1) / N, and the units' payloads = the bitpacked image, bit for bit; else AssertionError."""
        img = build_image(self.table, "bitpacked", 8)
        bits = np.unpackbits(img.arrays["image"].astype(np.uint8), bitorder="little")
        B = self.field_bits
        assert self.N * B == self.table.storage_bits, "per-unit bits times N differ from (5.1)"
        mine = np.unpackbits(self.payload, axis=1, bitorder="little")[:, :B].reshape(-1)
        if not np.array_equal(mine, bits[:self.N * B]):
            raise AssertionError("unit payloads differ from the bitpacked image")
        for k, ref in (("w", self.table.w), ("theta", self.table.theta), ("A", self.table.A)):
            if not np.array_equal(self._read[k], np.asarray(ref, dtype=np.int64)):
                raise AssertionError(f"read-out {k} differs from the table")

    # -- the query path ------------------------------------------------------------------------
    def broadcast(self, xq) -> np.ndarray:
        """The capped components (M, 3) broadcast for raw codes ``xq`` (clamped into range first)."""
        q = raw_codes(xq)
        return np.clip(q, 0, (1 << self.r_w) - 1) >> self.cap_shift

    def unit_distances(self, qc_row) -> np.ndarray:
        """Phase 2 literally: every unit's distance (N,) int64 to one broadcast query (3,)."""
        d = self.distance_components - np.asarray(qc_row, dtype=np.int64)[None, :]
        a = np.abs(d)
        if self.distance == "l2":
            return (a * a).sum(axis=1)
        return a.sum(axis=1) if self.distance == "l1" else a.max(axis=1)

    @staticmethod
    def winner_take_all(dist) -> int:
        """Phase 3 literally: the smallest distance, ties to the lowest unit index."""
        return int(np.argmin(dist))          # numpy's argmin returns the first of equal minima

    def winners(self, xq) -> np.ndarray:
        """Winner (M,) int64 of raw codes ``xq`` (M, 3): the exact nearest capped prototype by the distance."""
        qc = np.ascontiguousarray(self.broadcast(xq))
        if self._index is None:      # the lookup's static bucket index over the capped components
            self._index = csr_index(self.distance_components, self.width)
        out = np.empty(qc.shape[0], dtype=np.int64)
        _winners(qc, self._index, np.int64(_DCODE[self.distance]), out)
        return out

    def answer(self, xq, win) -> tuple[np.ndarray, np.ndarray]:
        """Phases 4-5: read-out of unit ``win[m]`` and (4.1) in the shared unit: joint codes (M, J), status (M,)."""
        q = raw_codes(xq)
        c = np.ascontiguousarray(win, dtype=np.int64).reshape(-1)
        if c.shape[0] != q.shape[0] or (c.size and (c.min() < 0 or c.max() >= self.N)):
            raise ValueError("one winner in [0, N - 1] per query is needed")
        v = self.table.kernel_view
        out = np.empty((q.shape[0], self.joints), dtype=np.int64)
        status = np.empty(q.shape[0], dtype=np.uint8)
        _answer(q, c, self._read["w"], self._read["theta"], self._read["A"], v.shifts, v.tmax,
                np.int64((1 << self.r_w) - 1), out, status)
        return out, status

    def lookup_codes(self, xq) -> tuple[np.ndarray, np.ndarray]:
        """The chip's lookup of raw codes ``xq`` (M, 3): joint codes (M, J) int64 and status (M,) uint8.

        Status bits as :func:`fixedpoint_som.lookup.lookup_codes`: 1 an input clamped, 2 an output saturated.
        """
        return self.answer(xq, self.winners(xq))

    def emulate(self, xq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The five phases one query at a time, literally (slow; for checks): winners, joint codes, status."""
        qc = self.broadcast(xq)
        win = np.array([self.winner_take_all(self.unit_distances(row)) for row in qc], dtype=np.int64)
        out, status = self.answer(xq, win)
        return win, out, status

    # -- cost --------------------------------------------------------------------------------
    def cycles(self, neighbours: int = KOHONEN_NEIGHBOURS) -> dict:
        """Cycles of each phase of a lookup, their sum, microseconds, and the Kohonen step."""
        s, L, N, P = self.spec, self.L, self.N, self.payload_components
        ph = {"broadcast": s.broadcast_cycles(L), "distance": s.distance_cycles(L),
              "winner": s.winner_cycles(N), "readout": s.readout_cycles(P), "linear_4_1": linear_cycles(self.joints)}
        total = sum(ph.values())
        assert total == s.lookup_cycles(L, N, P, self.joints)
        clk = s.clock(N)
        return {"phases": ph, "cycles_per_lookup": total, "clock_mhz": clk / 1e6, "us_per_lookup": total / clk * 1e6,
                "best_match_cycles": s.best_match_cycles(L, N),
                "cycles_per_learning_step": s.kohonen_step_cycles(L, N, neighbours), "neighbours": neighbours}


def _payload_bytes(table, B: int) -> np.ndarray:
    """(N, ceil(B/8)) uint8: neuron c's B field bits, bit-packed LSB first as in the bitpacked image."""
    img = build_image(table, "bitpacked", 8)
    bits = np.unpackbits(img.arrays["image"].astype(np.uint8), bitorder="little")[:table.N * B]
    per = bits.reshape(table.N, B)
    pad = (-B) % 8
    if pad:
        per = np.concatenate([per, np.zeros((table.N, pad), dtype=np.uint8)], axis=1)
    return np.packbits(per, axis=1, bitorder="little")


def _decode_payload(payload: np.ndarray, r_w: int, r_theta: int, r_A: int, joints: int = 3) -> dict:
    """The fields read back from every unit's payload: w (N,3), theta (N,J), A (N,J,3) int64."""
    N, J = payload.shape[0], joints
    bits = np.unpackbits(payload, axis=1, bitorder="little").astype(np.int64)
    vals = np.empty((N, 3 + 4 * J), dtype=np.int64)
    p = 0
    for k, r in enumerate(field_widths(r_w, r_theta, r_A, J)):
        weights = np.int64(1) << np.arange(r, dtype=np.int64)
        vals[:, k] = bits[:, p:p + r] @ weights
        p += r
    A = vals[:, 3 + J:]
    A = A - ((A >> (r_A - 1)) & 1) * (np.int64(1) << r_A)
    return {"w": np.ascontiguousarray(vals[:, 0:3]), "theta": np.ascontiguousarray(vals[:, 3:3 + J]),
            "A": np.ascontiguousarray(A.reshape(N, J, 3))}


# -- measurements ----------------------------------------------------------------------------

def evaluate_chip(chip: ChipTable, ts=None, n_random: int | None = None, seed: int | None = None) -> dict:
    """The chip's errors under the protocol of ``fpsom evaluate`` (:mod:`fixedpoint_som.measure`).

    A chip whose winner is the table's (:attr:`ChipTable.same_winner`: l2 on full-width
    components) answers every code as the table's exact search does -- checked here on the
    protocol's points -- so its errors *are* ``evaluate``'s, the same numbers (sampled points,
    the exact code errors of the worst and the ascent from them).  Any other chip (l1, linf,
    narrower components) picks other winners: its e_max is the largest of the sampled errors and
    of the exact code errors (C.1) of its own answers at the codes of the ``ASCENT_CELLS`` worst
    points and along a +-1 LSB ascent from the ``ASCENT_STARTS`` worst (``chip_protocol`` says which).
    """
    from fixedpoint_som.lookup import decode_joints, encode_positions, lookup_codes
    from fixedpoint_som.measure import DEFAULT_RANDOM, DEFAULT_SEED, evaluate, summarise, test_points
    tb = chip.table
    if ts is None:
        ts = test_points(tb.workspace, tb.shape, DEFAULT_RANDOM if n_random is None else n_random,
                         DEFAULT_SEED if seed is None else seed)
    xq, _ = encode_positions(tb, ts.points)
    codes, _ = chip.lookup_codes(xq)
    if chip.same_winner:
        want, _ = lookup_codes(tb, xq, "exact")
        if not np.array_equal(codes, want):
            raise AssertionError("an l2 chip on full-width components answered a code unlike the table")
        st = evaluate(tb, ts)
        st["chip_protocol"] = "fpsom evaluate (the chip's answers are the table's exact search)"
        return st
    th = decode_joints(tb, codes)
    cart = np.linalg.norm(tb.workspace.arm.table_fk(th) - ts.points, axis=1)   # FK of the table's joints
    joint = np.abs(th - ts.theta).max(axis=1)
    st = summarise(cart, joint)
    from fixedpoint_som.measure import errors_fixed
    table_cart, _ = errors_fixed(tb, ts)        # the table's worst samples are candidates for the chip too
    st["e_max_mm"] = max(st["e_max_mm"], _chip_ascent(chip, xq, cart, table_cart) * 1000.0)
    st["chip_protocol"] = ("samples + exact code errors of the chip's answers at the codes of its and the "
                           "table's worst samples and along a +-1 LSB ascent from them")
    return st


def _chip_ascent(chip: ChipTable, xq, cart, table_cart) -> float:
    """Largest exact code error (m) of the chip's answers at the codes of the chip's (``cart``) and the
    table's (``table_cart``) worst samples and along a +-1 LSB ascent from the worst of them."""
    from fixedpoint_som.certify import answer_code_errors
    from fixedpoint_som.measure.protocol import ASCENT_CELLS, ASCENT_STARTS, ASCENT_STEPS
    tb = chip.table
    top = (1 << chip.r_w) - 1
    if not len(cart):
        return 0.0
    k = min(len(cart), max(ASCENT_CELLS, ASCENT_STARTS))
    picks = []
    for c in (cart, table_cart):
        worst = np.argpartition(-c, k - 1)[:k]
        picks.append(worst[np.lexsort((worst, -c[worst]))])
    q = np.clip(np.asarray(xq, dtype=np.int64)[np.concatenate(picks)], 0, top)

    def err(c):
        return answer_code_errors(tb, c, chip.lookup_codes(c)[0])
    e = err(q)
    best = float(e.max())
    cur = q[np.argsort(-e, kind="stable")[:ASCENT_STARTS]]
    ce = err(cur)
    steps = np.array([d for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)], dtype=np.int64) - 1
    for _ in range(ASCENT_STEPS):
        nb = np.clip(cur[:, None, :] + steps[None, :, :], 0, top).reshape(-1, 3)
        ne = err(nb).reshape(len(cur), len(steps))
        j = ne.argmax(axis=1)
        up = ne[np.arange(len(cur)), j] > ce
        if not up.any():
            break
        cur[up] = nb.reshape(len(cur), len(steps), 3)[np.arange(len(cur)), j][up]
        ce[up] = ne[np.arange(len(cur)), j][up]
    return max(best, float(ce.max()))


def instructions(table, ws=None, count: int = 20, target: str | None = None) -> dict:
    """Instructions per lookup of the same table on ``target`` (default ``targets.DEFAULT``; generated C,
    native layout, -Os, qemu; deterministic).

    Grid search for a product lattice, exact search otherwise.  ``{"target", "target_search",
    "target_instructions", "target_note"}``; the count is the string "n/a" (and the note says why)
    when the target's toolchain or emulator is missing.
    """
    from . import targets
    from .counts import measurements
    from .toolchain import ToolMissing
    t = targets.get(target or targets.DEFAULT)
    search = "grid" if table.grid else "exact"
    try:
        rows, _ = measurements(table, ws or table.workspace, count=count, exact_count=min(count, 4),
                               layouts=(("native", 32),), searches=(search,), float_points=2, target=t)
    except ToolMissing as exc:
        return {"target": t.name, "target_search": search, "target_instructions": "n/a", "target_note": str(exc)}
    return {"target": t.name, "target_search": search, "target_instructions": rows[0]["median"],
            "target_note": f"{t.board}, -Os, native"}


def chip_report(table, preset_name: str, distance: str | None = None, n_random: int = 100_000, seed: int = 0,
                target: str | None = None, count: bool = True) -> dict:
    """What ``fpsom chip`` prints: capacity, cycles and us per lookup, the learning step, the measured
    errors at the chip's distance and component width, and the instruction count of the same table on
    ``target`` (a microcontroller of :mod:`firmware_model.targets`, default ``targets.DEFAULT``;
    ``count=False``: not measured)."""
    chip = ChipTable(table, preset_name, distance)
    chip.check_image()
    cyc = chip.cycles()
    st = evaluate_chip(chip, n_random=n_random, seed=seed)
    row = {"preset": chip.spec.name, "distance": chip.distance, "N": chip.N, "chips": chip.chips,
           "units_per_chip": chip.spec.units_per_chip if chip.spec.units_per_chip else "unlimited",
           "components": chip.L, "component_bits": chip.width, "r_w": chip.r_w,
           "field_bits_per_unit": chip.field_bits, "unit_components_used": chip.components_used,
           "cycles_per_lookup": cyc["cycles_per_lookup"],
           **{f"cycles_{k}": v for k, v in cyc["phases"].items()},
           "clock_mhz": cyc["clock_mhz"], "us_per_lookup": cyc["us_per_lookup"],
           "cycles_per_learning_step": cyc["cycles_per_learning_step"],
           "learning_neighbours": cyc["neighbours"], "energy_uj_per_lookup": "n/a",
           "e_max_mm": st["e_max_mm"], "e_mean_mm": st["e_mean_mm"], "e_p99_mm": st["e_p99_mm"],
           "joint_err_max_deg": st["e_joint_max_deg"], "protocol": st["chip_protocol"]}
    row.update(chip_bound(chip))
    if count:
        row.update(instructions(table, target=target))
    else:
        from . import targets
        row.update({"target": targets.get(target or targets.DEFAULT).name,
                    "target_search": "grid" if table.grid else "exact", "target_instructions": "n/a",
                    "target_note": "not measured (--no-count)"})
    return row


def chip_bound(chip: ChipTable) -> dict:
    """``e_bound_mm`` of the chip where its winner is the table's (the stored certificate, else certified now),
    or "n/a" and ``e_bound_note`` saying why not."""
    reason = chip.bound_reason()
    if reason is not None:
        return {"e_bound_mm": "n/a", "e_bound_note": reason}
    from fixedpoint_som.table import certificate_of
    c = certificate_of(chip.table)
    if c is not None:
        return {"e_bound_mm": c["e_bound_mm"], "e_bound_note": "the certificate stored in the table file"}
    from fixedpoint_som.certify import certify
    return {"e_bound_mm": certify(chip.table).bound * 1e3, "e_bound_note": "fpsom certify, computed now"}


def sweep_chip_columns(ws, rows: list[dict], preset_name: str, n_random: int, seed: int,
                       distance: str | None = None) -> list[dict]:
    """``fpsom sweep --chip``: per sweep row the chips, cycles per lookup and the errors on the chip.

    Adds ``chips``, ``chip_cycles_per_lookup``, ``chip_us_per_lookup``, ``chip_e_max_mm`` and
    ``chip_e_mean_mm`` to each row (the converged table of the row, rebuilt once per n, and
    the protocol's points of the sweep's n_random and seed).
    """
    from fixedpoint_som.measure import test_points
    from fixedpoint_som.table import build_converged, quantise_table
    cache: dict = {}
    for row in rows:
        n = int(row["n"])
        if n not in cache:
            ft = build_converged(ws, n)
            cache.clear()
            cache[n] = (ft, test_points(ws, ft.shape, n_random, seed))
        ft, ts = cache[n]
        chip = ChipTable(quantise_table(ft, row["r_w"], row["r_theta"], row["r_A"]), preset_name, distance)
        cyc = chip.cycles()
        st = evaluate_chip(chip, ts)
        row.update({"chips": chip.chips, "chip_cycles_per_lookup": cyc["cycles_per_lookup"],
                    "chip_us_per_lookup": cyc["us_per_lookup"], "chip_e_max_mm": st["e_max_mm"],
                    "chip_e_mean_mm": st["e_mean_mm"]})
    return rows


SWEEP_COLUMNS = ("chips", "chip_cycles_per_lookup", "chip_us_per_lookup", "chip_e_max_mm", "chip_e_mean_mm")


# -- the chip beside the microcontroller (``fpsom reproduce``) ---------------------------------------

MCU_HZ = 72e6   # the microcontroller's clock (a Cortex-M3's) assumed to turn instruction counts into time (1 instruction per cycle)
ERROR_CASES = (("ideal", "l2"), ("ideal", "l1"), ("ideal", "linf"), ("nm500", "l1"), ("nm500", "linf"))


def error_cost(table, ts, cases=ERROR_CASES) -> list[dict]:
    """Measured errors of ``table`` on the test set ``ts`` for each (preset, distance), against l2 at full r_w.

    ``ideal``/``l2`` is the integer lookup itself (components of r_w bits); the others show what
    the distance alone (ideal, full width) and the distance at 8-bit components (nm500) cost.
    """
    rows = []
    for name, d in cases:
        ch = ChipTable(table, name, d)
        st = evaluate_chip(ch, ts)
        rows.append({"chip": name, "distance": d, "component_bits": ch.width, "e_max_mm": st["e_max_mm"],
                     "e_mean_mm": st["e_mean_mm"], "e_p99_mm": st["e_p99_mm"]})
    ref = rows[0] if cases[0] == ("ideal", "l2") else None
    for r in rows:
        r["e_mean_vs_l2"] = r["e_mean_mm"] / ref["e_mean_mm"] if ref else float("nan")
        r["e_max_vs_l2"] = r["e_max_mm"] / ref["e_max_mm"] if ref else float("nan")
    return rows


def lookup_time_vs_n(ws, ns=(10, 20, 30, 40), r: int = 16, grid_measured=(10, 20), exact_measured=(5, 8, 10),
                     steps_per_neuron: int = 100, seed: int = 0, count: int = 20, exact_count: int = 3,
                     mcu_hz: float = MCU_HZ, target: str | None = None) -> dict:
    """Lookup time against N = n^3 for the chips (cycle model), a microcontroller's grid lookup and its
    exact search (``target`` of :mod:`firmware_model.targets`, default ``targets.DEFAULT``, the Cortex-M3).

    The chips' cycles come from :class:`ChipSpec` (modelled from the datasheets).  The target's counts
    are *measured* in qemu (:func:`firmware_model.counts.measurements`, native layout,
    r/r/r bits) for the grid lookup of the converged table at ``grid_measured`` and for the
    exact search of a *learned* table (``steps_per_neuron`` learning steps per neuron, seed
    ``seed``) at ``exact_measured``; at the other n the grid count is the median of the measured
    ones (it does not depend on N) and the exact count is the least-squares line a + b N through
    the measured points (*modelled*: right for a search whose cost is linear in N, as the
    brute-force C search is: ``--search brute``; the export's default exact search goes through a
    static bucket index and is nearly flat in N: ``mcu_indexed_instructions`` (median) and
    ``mcu_indexed_max_instructions`` (worst of the ``count`` lookups), measured at ``exact_measured`` only).  Time = instructions / ``mcu_hz`` (an estimate: 1 instruction per
    cycle, no flash wait states).  Raises ToolMissing without the target's toolchain or emulator.
    """
    from fixedpoint_som.learning import LearnConfig, train
    from fixedpoint_som.table import build_table
    from . import targets
    from .counts import measurements
    t = targets.get(target or targets.DEFAULT)
    grid_counts, exact_counts, indexed = {}, {}, {}
    for n in grid_measured:
        rows, _ = measurements(build_table(ws, n, r, r, r), ws, count=count, layouts=(("native", 32),),
                               searches=("grid",), float_points=1, target=t)
        grid_counts[n ** 3] = rows[0]["median"]
    for n in exact_measured:
        tb = train(ws, LearnConfig(shape=(n, n, n), steps=steps_per_neuron * n ** 3, r_w=r, r_theta=r, r_A=r,
                                   seed=seed)).table
        rows, _ = measurements(tb, ws, count=exact_count, exact_count=exact_count, layouts=(("native", 32),),
                               searches=("brute",), float_points=1, target=t)   # the sequential search (issue 11)
        exact_counts[tb.N] = rows[0]["median"]
        rows, _ = measurements(tb, ws, count=count, exact_count=count, layouts=(("native", 32),),
                               searches=("exact",), float_points=1, target=t)   # the export's default: the bucket index
        indexed[tb.N] = {"median": rows[0]["median"], "max": rows[0]["max"]}
    Ns = np.array(sorted(exact_counts), dtype=np.float64)
    b, a = np.polyfit(Ns, np.array([exact_counts[int(v)] for v in Ns], dtype=np.float64), 1) if len(Ns) > 1 \
        else (exact_counts[int(Ns[0])] / Ns[0], 0.0)
    grid_flat = float(np.median(list(grid_counts.values())))
    P = -(-bits_per_neuron(r, r, r) // 8)
    out = []
    for n in ns:
        N = n ** 3
        row = {"n": n, "N": N}
        for spec in (NM500, CM1K, IDEAL):
            cyc = spec.lookup_cycles(3, N, P)
            row[f"{spec.name}_chips"] = spec.chips(N)
            row[f"{spec.name}_cycles"] = cyc
            row[f"{spec.name}_us"] = cyc / spec.clock(N) * 1e6
        g = grid_counts.get(N)
        row["mcu_grid_instructions"] = g if g is not None else grid_flat
        row["mcu_grid_source"] = "measured" if g is not None else "modelled (flat)"
        e = exact_counts.get(N)
        row["mcu_exact_instructions"] = e if e is not None else float(a + b * N)
        row["mcu_exact_source"] = "measured" if e is not None else "modelled (a + b N)"
        row["mcu_grid_us"] = row["mcu_grid_instructions"] / mcu_hz * 1e6
        row["mcu_exact_us"] = row["mcu_exact_instructions"] / mcu_hz * 1e6
        ix = indexed.get(N)     # measured only: the index's candidates depend on the learned map
        row["mcu_indexed_instructions"] = ix["median"] if ix else "n/a"
        row["mcu_indexed_max_instructions"] = ix["max"] if ix else "n/a"
        row["mcu_indexed_us"] = ix["median"] / mcu_hz * 1e6 if ix else "n/a"
        out.append(row)
    return {"rows": out, "exact_fit": {"a": float(a), "b_per_neuron": float(b)}, "grid_measured": grid_counts,
            "exact_measured": exact_counts, "indexed_measured": indexed, "mcu_hz": mcu_hz, "r": r,
            "target": t.name}
