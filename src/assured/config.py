"""The paper's numbers, in one place.

Liendro & Zudaire use a ceiling camera over a workspace of about 2 m x 3 m, divided into 4 x 5
cells of 60 px = 400 mm; the Motion Handler reports arrival within 15 px (100 mm) of the cell
centre; the heading loop is a proportional controller Kp = 3.12 on theta(s)/V(s) = K/(s(s+D)).
Every default in the package comes from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

GRID_ROWS: Final = 4
GRID_COLS: Final = 5
CELL_PX: Final = 60
CELL_MM: Final = 400.0
MM_PER_PX: Final = CELL_MM / CELL_PX  # 6.67 mm per pixel
ARRIVAL_TOLERANCE_PX: Final = 15
HEADING_KP: Final = 3.12
TURN_RADIUS_PX: Final = 15
MISSION_MAX_MINUTES: Final = 30

#: Threads that numpy's BLAS (OpenBLAS) may start, set by the ``assured`` command when the user
#: has not set ``OPENBLAS_NUM_THREADS``: synthesis and checking do no linear algebra, the rest
#: multiplies small matrices, and the pool OpenBLAS starts when numpy is imported (one thread per
#: core) costs more CPU time than the whole of a small mission's synthesis.
BLAS_THREADS: Final = 1

#: Largest game the product construction builds before giving up with a clear error.
MAX_GAME_STATES: Final = 20_000_000

#: The memory budget of ``synth``, ``check`` and ``explain`` (``--max-memory``) when none is
#: given: this share of the machine's physical memory (the whole process takes about 0.7 KB per
#: game state, so 2 GB holds about three million states). Past the budget an allocation fails and
#: the command stops with exit 4 instead of driving the machine into swap.
MEMORY_BUDGET_SHARE: Final = 0.8
#: used where the machine's memory cannot be read
MEMORY_BUDGET_FALLBACK_MB: Final = 4096

#: Fair visit and fair patrolling over at most this many locations compile their exact monitor
#: (2^n - 1 states; at 10, a game of about 250 000 states on a 8 x 16 grid, synthesised in about
#: 2 s); over more, a sound strengthening with a linear monitor (docs/semantics.md).
FAIR_EXACT_LOCATIONS: Final = 10

#: Whether ``assured synth`` explores the composition on the fly (directed synthesis of a
#: non-blocking controller, ``--directed``) rather than building the whole reachable game.
SYNTH_DIRECTED: Final = False
#: Long work (synthesis, checking, explanation, FSP composition) shows a progress line on a
#: terminal's stderr once it has lasted this long, and redraws it at most this often.
PROGRESS_DELAY_S: Final = 1.0
PROGRESS_REDRAW_S: Final = 0.1
#: Largest closed loop (environment x controller) the independent checker explores.
MAX_CLOSED_LOOP_STATES: Final = 5_000_000
#: Largest graph (in transitions) whose strongly connected components the checker finds with its
#: own pure-Python algorithm (about 3 us a transition); larger ones use scipy's compiled one,
#: whose import (about 0.2 s, 0.8 G instructions) costs more than the Python loop below this size.
CHECKER_OWN_SCC_MAX_TRANSITIONS: Final = 50_000

#: Largest intermediate product of a composition built two processes at a time; past it the
#: composition is explored as a whole (``lts.compose``), since a product of some of the
#: components may be far larger than the whole.
MAX_BINARY_INTERMEDIATE_STATES: Final = 250_000

#: Largest parallel composition whose states get names such as ``(Rest[1][2],Q0)``: beyond it
#: the names (strings as long as the composition is deep) would cost more memory than the LTS,
#: and states are shown by number (``Q17``).
MAX_NAMED_PRODUCT_STATES: Final = 200_000

#: Largest product of two LTSs whose visited pairs are kept in a dense table (one byte a pair)
#: while it is explored; larger ones keep them as sorted runs.
MAX_DENSE_PRODUCT_PAIRS: Final = 1 << 26

#: Deepest nesting of operators a parsed formula may have (``a || b || c`` nests 2 deep): the
#: planning layer walks formulas recursively, and this keeps it far from Python's recursion limit.
MAX_FORMULA_DEPTH: Final = 200

# -- Perception (ceiling camera, colour-tag detector) -------------------------------------------
#: (width, height) of the ceiling camera's frames in pixels.
CAMERA_IMAGE_SIZE_PX: Final = (640, 480)
#: Frame rate of the ceiling camera (frames per second).
CAMERA_FPS: Final = 30.0
#: The camera counts as lost when it gives no frame for this long.
CAMERA_TIMEOUT_S: Final = 1.0
#: A cell is an obstacle when blue covers more than this fraction of it (the former rule; the
#: detector now blocks every cell an obstacle enters beyond OBSTACLE_MARGIN_PX).
OBSTACLE_MIN_COVERAGE: Final = 0.3
#: An obstacle reaching into a cell by more than this (grid pixels; 3 px = 20 mm on the paper's
#: floor) blocks the cell: a half-blocked cell is blocked.
OBSTACLE_MARGIN_PX: Final = 3.0
#: After the first frame, the obstacle watcher looks for new obstacles at this rate (frames per
#: second; every ``CAMERA_FPS / OBSTACLE_WATCH_HZ``-th frame), conservatively as the first frame.
OBSTACLE_WATCH_HZ: Final = 5.0
#: A new obstacle counts only once it is seen in this many consecutive watched frames (a flicker
#: of one frame never stops the robot): 2 at 5 Hz confirms 0.2 .. 0.4 s after it appeared.
OBSTACLE_CONFIRM_FRAMES: Final = 2
#: The latency budget: a frame or pose measured longer ago than this (from its capture) is stale
#: and counts as lost, whether it comes from the local camera or over the network: the heading
#: loop (omega_n about 4 rad/s) oscillates beyond about 300 ms from frame to command.
LATENCY_BUDGET_S: Final = 0.3

# -- Enactor (plan interpreter and event queue) --------------------------------------------------
#: Period of the Enactor's own loop in threaded mode: how often it calls every hybrid module's
#: ``update`` (events are handled as soon as they arrive, whatever the period).
ENACTOR_TICK_S: Final = 0.02
#: How long the rig waits for each part (robot, camera) to connect before giving up.
SETUP_TIMEOUT_S: Final = 10.0

# -- Dashboard (the live view in a browser) -----------------------------------------------------
#: Where the dashboard listens by default: loopback only (any other address needs a token).
DASHBOARD_HOST: Final = "127.0.0.1"
DASHBOARD_PORT: Final = 8000
#: Most updates per second sent to a browser (telemetry comes at the camera rate, 30 fps).
DASHBOARD_UPDATE_HZ: Final = 60.0
#: Most camera frames per second JPEG-encoded for the page.
DASHBOARD_FRAME_HZ: Final = 15.0
#: A browser that has taken no update for this long is dropped (never waited for).
DASHBOARD_STALL_S: Final = 2.0
#: Largest message a browser may send (its commands are a few dozen bytes).
DASHBOARD_MAX_MESSAGE_BYTES: Final = 4096
#: A watched simulation runs at this multiple of real time.
DASHBOARD_PACE: Final = 1.0

# -- Motion control and the simulated robot (hybrid layer: Motion Handler / Motion Control) --
#: Phase I ends (start driving) when the heading error is below this, in degrees.
MOTION_ALIGN_DEG: Final = 10.0
#: While driving, go back to turning in place only when the heading error exceeds this.
MOTION_REALIGN_DEG: Final = 35.0
#: Common PWM of both wheels while driving (open loop, as the paper's forward motion).
MOTION_FORWARD_PWM: Final = 0.4
#: The Motion Handler faults when no fresh pose has arrived for this long while moving.
POSE_TIMEOUT_S: Final = 2.0
#: The Motion Handler faults when the wheels are commanded but the robot makes no progress.
STALL_TIMEOUT_S: Final = 3.0

# -- Simulation runs (``assured sim``, ``assured run``) ------------------------------------------
#: A simulated run ends after this many complete patrol rounds.
SIM_ROUNDS: Final = 3
#: The robot's footprint as a disc around its tag centre, for the forbidden-cell check (px).
FOOTPRINT_RADIUS_PX: Final = 10.0
#: The alert may follow the robot into (or out of) the alert zone this late before it counts
#: as wrong in a run's report (s).
ALERT_LATENCY_BOUND_S: Final = 5.0
#: A run on a robot waits this long for the camera's first frame (the obstacles and the start
#: cell are read off it) before it gives up (s).
FIRST_FRAME_TIMEOUT_S: Final = 10.0

# -- Identification and tuning of the heading loop ------------------------------------------------
#: Differential command and duration of the step that ``assured step-log`` records.
STEP_LOG_U: Final = 1.0
STEP_LOG_SECONDS: Final = 3.0
#: Damping ratio of the heading loop that ``assured tune`` proposes a gain for.
TUNING_DAMPING: Final = 0.7

# -- The serial robot (Arduino UNO firmware, USB serial, docs/hardware.md) --------------------
#: Baud rate of the USB serial link to the Arduino.
SERIAL_BAUD: Final = 115200
#: The firmware stops the motors when no valid wheel command arrives for this long (ms).
WATCHDOG_MS: Final = 300
#: After opening the port, wait this long for the firmware's hello: the UNO resets when the
#: port opens (DTR) and its bootloader runs for up to about 2 s first.
SERIAL_BOOT_WAIT_S: Final = 2.5
#: The host pings the firmware this often while no other frame goes out (the heartbeat).
SERIAL_HEARTBEAT_S: Final = 0.1
#: No valid frame from the firmware for this long means the link is lost.
SERIAL_LINK_TIMEOUT_S: Final = 0.5
#: A command not acknowledged within this long is sent again (at most SERIAL_RETRIES times).
SERIAL_ACK_TIMEOUT_S: Final = 0.05
SERIAL_RETRIES: Final = 3
#: After losing the port, try to open it again this often.
SERIAL_RECONNECT_S: Final = 0.5
#: Below this supply voltage (a 2S lithium pack at 3.2 V per cell) the robot faults.
LOW_SUPPLY_MV: Final = 6400
#: The virtual Arduino's boot delay after the port opens (the real UNO takes about 1.6 s).
VIRTUAL_BOOT_MS: Final = 200

# -- Transport (frames, poses and telemetry between hosts) ---------------------------------------
#: (A frame or pose older than LATENCY_BUDGET_S, above, is stale.)
#: No fresh frame (or pose) from the network for this long is a lost camera.
NETWORK_CAMERA_TIMEOUT_S: Final = 1.0
#: Where ``camera-serve`` publishes by default: ``KEY/frames``, ``KEY/poses``, ``KEY/clock/...``.
CAMERA_KEY: Final = "assured/camera"
#: Robots publish their telemetry under ``TELEMETRY_KEY/<robot name>``.
TELEMETRY_KEY: Final = "assured/robots"
#: The Zenoh endpoint ``camera-serve`` listens on by default (loopback: nothing leaves the host
#: unless the user names another address).
TRANSPORT_ENDPOINT: Final = "tcp/127.0.0.1:7447"
#: JPEG quality of published frames (OpenCV's scale, 0..100).
JPEG_QUALITY: Final = 80
#: Messages a subscriber holds before the oldest is dropped (a slow subscriber keeps the newest).
TRANSPORT_INBOX: Final = 64
#: How often the subscriber re-measures the clock offset to the publisher.
CLOCK_SYNC_PERIOD_S: Final = 1.0


# -- What the command line accepts (``assured.cli_types`` checks every option against these) -------
@dataclass(frozen=True)
class Range:
    """The finite numbers an option accepts: ``low`` to ``high``, each end open or closed.

    >>> str(Range(0.0, 1.0, low_open=True))
    '0 < value <= 1'
    >>> 2.0 in Range(0.0, 1.0, low_open=True)
    False
    """

    low: float
    high: float
    low_open: bool = False
    high_open: bool = False

    def __contains__(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def __str__(self) -> str:
        def shown(end: float) -> str:
            return str(int(end)) if float(end).is_integer() and abs(end) < 1e15 else f"{end:g}"

        return (f"{shown(self.low)} {'<' if self.low_open else '<='} value "
                f"{'<' if self.high_open else '<='} {shown(self.high)}")


#: Seeds of the simulated noise: numpy's generators take any non-negative integer; 32 bits is
#: the range every seeded part (robot noise, camera, lighting) reproduces the same way.
SEED_RANGE: Final = Range(0, 2**32 - 1)
#: Simulated time limit of ``sim`` (minutes) and ``run --duration`` (seconds): the paper's
#: missions last under 30 minutes, a battery over an hour; a day is the most that makes sense.
SIM_MINUTES_RANGE: Final = Range(0.0, 24 * 60.0, low_open=True)
RUN_SECONDS_RANGE: Final = Range(0.0, 24 * 3600.0, low_open=True)
#: Patrol rounds before a run stops.
SIM_ROUNDS_RANGE: Final = Range(1, 100_000)
#: Footprint radius for the forbidden-cell check: 0 (the tag centre only) up to the largest cell
#: the camera image holds.
FOOTPRINT_RANGE_PX: Final = Range(0.0, float(min(CAMERA_IMAGE_SIZE_PX)))
#: Chance that a move's way is blocked (1 would block every move: the mission could never go on).
FAIL_RATE_RANGE: Final = Range(0.0, 1.0, high_open=True)
#: A simulated cell must hold the robot's turn: the Motion Handler declares arrival up to
#: ARRIVAL_TOLERANCE_PX from the centre, and turning in place swings the tag on a circle of
#: TURN_RADIUS_PX about the axle (up to twice that away); a smaller cell lets a turn carry the
#: tag into the neighbouring cell (the run then faults with "the robot left its path").
SIM_MIN_CELL_PX: Final = ARRIVAL_TOLERANCE_PX + 2 * TURN_RADIUS_PX
#: Plant gain K (rad/s^2 per unit of PWM), pole D (1/s) and proportional gains Kp that ``tune``
#: designs with: six decades around the paper's robot (K = 5, D = 5.5, Kp = 3.12); beyond them the
#: closed loop's time scales (1/D, 1/sqrt(K Kp)) leave what a step response can be computed on.
PLANT_GAIN_K_RANGE: Final = Range(1e-3, 1e3)
PLANT_POLE_D_RANGE: Final = Range(1e-3, 1e3)
HEADING_KP_RANGE: Final = Range(1e-3, 1e3)
#: Damping ratio ``tune`` proposes a gain for: a P loop on K/(s(s+D)) has complex poles for
#: 0 < zeta < 1 and a double real pole at 1; an overdamped loop is not what the design is for.
#: Below 0.01 the loop would ring for hundreds of periods (and zeta^2 in the gain's formula
#: underflows to 0 for the tiniest values), so that is the lower end.
TUNING_DAMPING_RANGE: Final = Range(0.01, 1.0)
#: Differential command of a step log (each wheel's PWM is limited to 1).
STEP_LOG_U_RANGE: Final = Range(-1.0, 1.0)
#: Length of the turn a step log records: long enough for the turn rate to settle (1/D is about
#: 0.2 s), and a turn of minutes is no step response (and its samples would fill memory).
STEP_LOG_SECONDS_RANGE: Final = Range(0.1, 600.0)
#: Dashboard port (0: any free port).
PORT_RANGE: Final = Range(0, 65535)
#: The firmware's watchdog timeouts (firmware/src/protocol.h: kMinWatchdogMs, kMaxWatchdogMs).
WATCHDOG_RANGE_MS: Final = Range(20, 5000)
#: ``run --link-timeout``: a lost link must be noticed within seconds; below two heartbeats
#: every quiet moment would look like one
SERIAL_LINK_TIMEOUT_RANGE_S: Final = Range(2 * SERIAL_HEARTBEAT_S, 10.0)
#: ``--max-memory`` in MB: below about 256 MB the interpreter, numpy and its BLAS buffers alone
#: would not start
MEMORY_BUDGET_RANGE_MB: Final = Range(256, 2**24)
#: Frame rate of ``camera-serve`` (frames per second) and how many frames it serves (0: no end).
CAMERA_FPS_RANGE: Final = Range(0.0, 240.0, low_open=True)
FRAME_COUNT_RANGE: Final = Range(0, 2**31 - 1)
#: JPEG quality of published frames (OpenCV's scale).
JPEG_QUALITY_RANGE: Final = Range(1, 100)
#: Seconds without a fresh network frame before the robot stops (beyond a minute the robot would
#: drive blind far too long).
CAMERA_TIMEOUT_RANGE_S: Final = Range(0.0, 60.0, low_open=True)
#: Frames ``calibrate`` samples from a camera.
CALIBRATION_FRAMES_RANGE: Final = Range(1, 1000)

# -- Trusting an identification (``assured identify``, ``tune --log``) ----------------------------
#: A fit is not trusted when the step log has fewer samples after the step than this (a few
#: time constants of the turn-rate lag at the camera's 30 fps).
IDENTIFY_MIN_STEP_SAMPLES: Final = 20
#: ... when the heading turns less than this after the step (rad): a constant heading carries
#: no information about K or D (the robot did not turn: no excitation).
IDENTIFY_MIN_TURN_RAD: Final = 0.2
#: ... when the model explains less than this share of the heading's variance (R^2).
IDENTIFY_MIN_R_SQUARED: Final = 0.95
#: ... when the standard deviation of K or D, from the fit's covariance, exceeds this share of
#: the value.
IDENTIFY_MAX_RELATIVE_STD: Final = 0.1
