"""What the CLI says about input points that miss the table's cube (``lookup``, ``evaluate --samples``)."""
from __future__ import annotations

# the share of points outside the cube from which the CLI warns (lookup) or names the likely cause (evaluate)
LARGE_SHARE = 0.1


def _inside(x, lo, edge, tol: float = 1e-9):
    import numpy as np
    return np.all((x >= lo - tol) & (x <= lo + edge + tol), axis=1)


def outside_note(x, origin, edge, what: str = "points") -> str | None:
    """One sentence when at least :data:`LARGE_SHARE` of the points ``x`` (M, 3) m lie outside the cube
    [origin, origin + edge]^3, with the likely cause (millimetres or centimetres given for metres, another
    frame); None otherwise."""
    import numpy as np
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    if not len(x):
        return None
    lo = np.asarray(origin, dtype=np.float64)
    out = ~_inside(x, lo, edge)
    share = float(out.mean())
    if share < LARGE_SHARE:
        return None
    for scale, unit in ((1e-3, "millimetres"), (1e-2, "centimetres")):
        if _inside(x[out] * scale, lo, edge).mean() >= 0.5:
            cause = f"they look like {unit}: x,y,z are metres (divided by {1 / scale:g} they lie in the cube)"
            break
    else:
        cause = ("likely cause: a different frame than the arm's base frame, or a different cube than the "
                 "table's; check the units too (x,y,z are metres)")
    cube = (f"the table's cube: origin ({', '.join(f'{v:g}' for v in lo)}) m, edge {edge:g} m")
    return (f"{int(out.sum())} of {len(x)} {what} ({100 * share:.0f} %) lie outside the cube ({cube}); {cause}")
