"""The error protocol, the linear path (Fig. 4) and the fit e^LA = C n^b (4.3, 4.4)."""
from .protocol import (DEFAULT_RANDOM, DEFAULT_SEED, PROTOCOL_VERSION, TestSet, test_points, summarise, errors_float, errors_fixed, evaluate, evaluate_steps, blocked_points)  # noqa: F401
from .path import (PATH_MAXIMA, default_path, path_errors)  # noqa: F401
from .fit import (fit_power_law, measure_la, TAYLOR_EXPONENT, fit_la)  # noqa: F401
from .vertex import evaluate_vertex  # noqa: F401,E402
