"""Learning a table with the robot in the loop: lattice, densities, Kohonen (2.2), output learning (2.4, 4.2), map quality."""
from .lattice import (SCHEDULE_KINDS, NEIGHBOURHOODS, Lattice, neighbour_offsets, Schedule, Neighbourhood, SCHEDULE_SYNTAX, ScheduleSyntaxError, parse_schedule)  # noqa: F401
from .densities import (Density, Uniform, HotSpot, Samples, read_samples, make_density)  # noqa: F401
from .motor import (RULES, MODES, ROUNDINGS, LearnConfig, default_schedules, LearnResult, initial_state, float_errors, Learner, train, STEPS_PER_NEURON, ScheduleOptionError, config_from_options, k_joint_format, null_target, null_basis, null_curvature, newton_directions, EXPLORE, FORWARD_RATE)  # noqa: F401
from .quality import (kohonen, information_out, information_out_given_in, map_quality, magnification_1d, magnification_3d, NoMagnificationExponent, TooFewUnits, magnification)  # noqa: F401
# jitted building blocks: one text per equation, for both arithmetics (see ._kernels)
from ._kernels import kohonen_step, output_step, estimates, forward_step, null_step, MotorView, KohonenView  # noqa: F401,E402
from .logdata import (LOG_COLUMNS, read_log, SENSOR_TOLERANCE, CubeAdmission, admit_to_cube, log_learning_steps, LOG_REST, LOG_REST_TAU, LOG_REST_STAIRS, log_rest_steps, rest_rates, epoch_indices, local_gains, log_format, heldout_errors, arm_errors, train_from_log, train_from_log_stream, simulate_log, log_text)  # noqa: F401,E402
from .relearn import (FROZEN_GAMMA_W, RELEARN_GAMMA_O, RELEARN_SIGMA_O, RELEARN_MOVES, RELEARN_ROUNDING, RELEARN_HEADROOM, RELEARN_REACH, correction_gradient, relearn, with_headroom, relearn_config)  # noqa: F401,E402
