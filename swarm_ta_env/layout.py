"""Index constants of the engine's packed arrays (shared by the compiled kernels and Python).

Robot state is one float64 array ``robots[B, N_FIELDS, N]`` (field-major, so each field is a
contiguous row of N robots); parameters are one float64 vector ``params[N_PARAMS]``; per-run
metrics are ``metrics[B, N_METRICS]``. Keeping them packed keeps kernel signatures short;
:class:`swarm_ta_env.engine.EngineState` gives every field a name.
"""

# robots[b, FIELD, n]
POS_X = 0  # m
POS_Y = 1  # m
HEADING = 2  # rad
MOTION = 3  # 0 FORWARD, 1 TURN
MOTION_TIMER = 4  # s left in the current motion state
TURN_DIR = 5  # +1 counter-clockwise, -1 clockwise
CLOCK = 6  # s until the next control loop (async) / unused (sync)
GENOME = 7  # x_n in [0, 1]
MSG_Y = 8  # y_n, +1 or -1 (message field)
MSG_RHO = 9  # rho_n (message field)
PI = 10  # Pi_n measured at the robot's last loop
F_CACHE = 11  # noise-free f(x_n), kept current
XBAR_LOCAL = 12  # mean genome of robots in range (itself included) at the last loop
NOISE_F = 13  # noise added to f at the last loop
NOISE_G = 14  # noise added to g at the last loop
N_IN_RANGE = 15  # robots in communication range at the last loop, itself included
AHEAD = 16  # scratch: obstacle ahead this tick
HEAD_COS = 17  # cos(heading), kept current
HEAD_SIN = 18  # sin(heading)
SAFE_UNTIL = 19  # no other robot can be within sense range before this tick
N_FIELDS = 20

FORWARD = 0.0
TURN = 1.0

# params[P]
P_SIDE = 0
P_SPEED = 1
P_OMEGA = 2
P_SENSE_R = 3
P_SENSE_COS = 4
P_FWD_MEAN = 5
P_TURN_MAX = 6
P_COMM_R = 7
P_DT = 8
P_LOOP_MEAN = 9
P_SYNC = 10
P_PERIOD_TICKS = 11
P_SNAPSHOT = 12
P_NOISE = 13
P_W = 14
P_CELL_W = 15
P_NCX = 16
P_INIT_LO = 17  # initial genomes ~ U(P_INIT_LO, P_INIT_HI)
P_INIT_HI = 18
N_PARAMS = 19

# message fields, inbox_msg[b, n, slot, MSG_*] and last_broadcast[b, n, MSG_*]
M_X = 0
M_PI = 1
M_Y = 2
M_RHO = 3
N_MSG = 4

# metrics[b, METRIC]
MT_PEAK_F = 0
MT_PEAK_L = 1
MT_PEAK_G = 2
MT_PEAK_TICK = 3
MT_SUM_F = 4
MT_L = 5
MT_G = 6
MT_F = 7
MT_XBAR = 8
MT_OVERFLOW = 9  # messages dropped because an inbox was full
MT_LOOPS = 10  # control loops fired (all robots)
N_METRICS = 11

# series[b, SERIES, tick]
S_F = 0
S_L = 1
S_G = 2
S_XBAR = 3
