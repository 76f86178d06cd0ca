"""Storage order of the engine's arrays (kernels read names, :mod:`swarm_ta_env.sim.state`).

Robot state is stored as one float64 block ``robots[B, N_FIELDS, N]`` (field-major, so each
field is a contiguous row of N robots); :func:`swarm_ta_env.sim.state.robots_of` names the rows
for the kernels, and Python-side views (``SwarmEngine.genomes`` ...) index them with these
constants. Per-run metrics are ``metrics[B, N_METRICS]``, series ``series[B, S, T]``, messages
``(x, Pi, y, rho)`` in the last axis of the inbox arrays.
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
HEAD_COS = 17  # cos(heading) of a FORWARD robot (set at reset and when a turn ends; stale while turning)
HEAD_SIN = 18  # sin(heading), as HEAD_COS
SAFE_UNTIL = 19  # no other robot can be within sense range before this tick
N_FIELDS = 20

FORWARD = 0.0
TURN = 1.0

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
