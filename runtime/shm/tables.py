"""The blackboard's tables, with UPennalizers 2013 field names (shared/reference/upenn-runtime.md §2.2).

Units follow the runtime's conventions: m, s, rad, rad/s, m/s^2, kg (FSRs), A, degC. Dimensionless
values have an empty unit or a range such as "0..1"; enums list their codes in the description.
Like UPenn, numbers are float64 so any module can treat a field as "a double array".
The raw image buffers of vcm.image (yuyv, labelA, labelB) are uint8 byte buffers sized for the
top camera (640x480); a smaller image fills their start, row-major, as `width`/`height` say.

Later modules add their tables with `register(TableSchema(...))` at import time.
"""
from __future__ import annotations

from runtime.nao import JOINT_NAMES, NUM_JOINTS

from .schema import TableSchema, array, buffer, scalar, text

TABLES: dict[str, TableSchema] = {}

NUM_PLAYERS = 5  # SPL 2013: five robots per team (UPenn sizes gcm.game.penalty by nPlayers)
FSM_STATE_WIDTH = 32
FSM_LAST_WIDTH = 160  # "from -event-> to values" of a state machine's last transition


def register(schema: TableSchema, replace: bool = False) -> TableSchema:
    """Add a table to `TABLES`. Re-registering an identical schema is a no-op; a different one
    under the same key is an error unless `replace`."""
    old = TABLES.get(schema.key)
    if old is not None and old != schema and not replace:
        raise ValueError(f"table {schema.key} is already registered with a different schema")
    TABLES[schema.key] = schema
    return schema


def get_table(key: str) -> TableSchema:
    try:
        return TABLES[key]
    except KeyError:
        raise KeyError(f"unknown table {key!r}; tables: {', '.join(sorted(TABLES))}") from None


J = NUM_JOINTS
JL = JOINT_NAMES  # element labels of the per-joint arrays (UPenn joint order)

# vcm.image buffer sizes, for the largest image (the top camera, 640x480; the bottom is 320x240).
IMAGE_MAX_WIDTH, IMAGE_MAX_HEIGHT = 640, 480
SCALE_B = 4
YUYV_BYTES = 2 * IMAGE_MAX_WIDTH * IMAGE_MAX_HEIGHT                 # 614400
LABEL_A_BYTES = (IMAGE_MAX_WIDTH // 2) * (IMAGE_MAX_HEIGHT // 2)    # 76800 (320x240)
LABEL_B_BYTES = LABEL_A_BYTES // (SCALE_B * SCALE_B)                # 4800 (80x60)

# ---- dcm: the NaoQi-side device tables (the simulator plays the DCM) ------------------------------

DCM_SENSOR = register(TableSchema("dcm", "sensor", (
    scalar("time", "s", "platform time of this sensor sample"),
    scalar("count", "", "number of DCM cycles since start"),
    array("position", J, "rad", "measured joint angles, UPenn joint order", labels=JL),
    array("command", J, "rad", "joint targets the DCM is currently applying", labels=JL),
    array("imuAngle", 2, "rad", "torso roll, pitch (AngleX, AngleY)"),
    array("imuAcc", 3, "m/s^2", "torso acceleration x, y, z"),
    array("imuGyr", 3, "rad/s", "torso angular rate GyrX, GyrY, GyrRef(z)"),
    array("imuGyr0", 3, "rad/s", "gyro bias estimated at start-up (Body calibration)"),
    array("hardness", J, "0..1", "joint stiffness in effect", labels=JL),
    array("current", J, "A", "joint motor current", labels=JL),
    array("temperature", J, "degC", "joint motor temperature", labels=JL),
    scalar("button", "", "chest button: 1 pressed, 0 released"),
    array("bumperLeft", 2, "", "left foot bumpers (left, right): 1 pressed"),
    array("bumperRight", 2, "", "right foot bumpers (left, right): 1 pressed"),
    array("fsrLeft", 4, "kg", "left foot pressure sensors FL, RL, FR, RR"),
    array("fsrRight", 4, "kg", "right foot pressure sensors FL, RL, FR, RR"),
    array("usLeft", 10, "m", "left sonar echoes, nearest first"),
    array("usRight", 10, "m", "right sonar echoes, nearest first"),
    scalar("usCommand", "", "sonar mode last sent to the device"),
    scalar("batteryCharge", "0..1", "battery state of charge"),
    scalar("batteryCurrent", "A", "battery current (negative while discharging)"),
), "device sensors, written by the platform every 10 ms cycle"))

DCM_ACTUATOR = register(TableSchema("dcm", "actuator", (
    scalar("time", "s", "platform time the commands were written"),
    scalar("count", "", "number of command updates"),
    scalar("disable", "", "1 disables all actuator output"),
    array("position", J, "rad", "joint targets sent to the motors after velocity limiting", labels=JL),
    array("hardness", J, "0..1", "joint stiffness; joints with hardness <= 0 are not driven", labels=JL),
    array("command", J, "rad", "joint targets requested by motion", labels=JL),
    array("velocity", J, "rad/s", "per-joint speed limit toward command; 0 = unlimited", labels=JL),
    scalar("us", "", "sonar mode command"),
    array("ledChest", 3, "0..1", "chest LED red, green, blue"),
    array("ledFootLeft", 3, "0..1", "left foot LED red, green, blue"),
    array("ledFootRight", 3, "0..1", "right foot LED red, green, blue"),
    array("ledFaceLeft", 24, "0..1", "left eye: 8 LEDs x (red, green, blue)"),
    array("ledFaceRight", 24, "0..1", "right eye: 8 LEDs x (red, green, blue)"),
    array("ledEarsLeft", 10, "0..1", "left ear LED intensities"),
    array("ledEarsRight", 10, "0..1", "right ear LED intensities"),
), "device commands, written by motion and read by the platform"))

DCM_GPS = register(TableSchema("dcm", "gps", (
    scalar("time", "s", "simulation time of this sample"),
    array("pose", 3, "m, m, rad", "true torso pose on the field x, y, heading"),
    array("ball", 3, "m", "true ball centre in the field frame"),
    array("ballRel", 3, "m", "true ball centre relative to the robot (x ahead, y left, z up)"),
), "ground truth (simulation only; Webots' GPS, UPenn's gpspose): benchmarks and the field view "
   "compare the world model with it; robot software never reads it"))

# ---- vcm: vision ------------------------------------------------------------------------------------
#
# Written by the cognition loop (runtime/cognition.py: vcm.camera, vcm.image metadata) and the
# Vision module (runtime/vision/vision.py: vcm.image buffers, the percept tables, vcm.status), or
# by the oracle percept source in "oracle" perception (the same fields; vcm.status.oracle = 1).
# A percept table is rewritten whole for every processed frame: fields a detector does not give,
# and every field of a detector that raised or found nothing, are 0.
#
# The detectors' `to_vcm()` must give exactly these fields (positions in the robot's ground
# frame, m, as (x, y, z, 1) for the v vectors; image positions in label A pixels unless the name
# says B; boxes are (x0, x1, y0, y1) in UPenn's order):
#   vcm.ball   detect centroid[2] v[4] r dr da axisMajor axisMinor
#   vcm.goal   detect color type v1[4] v2[4] postBoundingBox1[4] postBoundingBox2[4]
#              postCentroid1[2] postCentroid2[2] postAxis1[2] postAxis2[2]
#              postOrientation1 postOrientation2
#   vcm.line   detect nLines v1x[12] v1y[12] v2x[12] v2y[12]
#              endpoint11[12] endpoint12[12] endpoint21[12] endpoint22[12] v[4] angle
#   vcm.corner detect type vc0[4] v10[4] v20[4] v[4] v1[4] v2[4]
#   vcm.spot   detect color v[4] bboxB[4]
# detect_lines gives lines and corners: its to_vcm() returns {"vcm.line": {...}, "vcm.corner": {...}}.

VCM_CAMERA = register(TableSchema("vcm", "camera", (
    scalar("select", "", "camera of the current frame: 0 top, 1 bottom"),
    scalar("command", "", "camera request: -1 alternate top/bottom, 0 top, 1 bottom"),
    scalar("ncamera", "", "number of cameras"),
    scalar("height", "m", "camera height above the ground"),
    scalar("bodyTilt", "rad", "torso pitch used in the camera transform"),
    scalar("bodyHeight", "m", "torso height used in the camera transform"),
    scalar("rollAngle", "rad", "torso roll used in the camera transform"),
    scalar("yuyvType", "", "image subsampling in use: 1 full, 2 half, 3 quarter"),
    scalar("broadcast", "", "monitor broadcast level (0 off)"),
    scalar("teambroadcast", "", "1 when team messages and GameController are active"),
), "camera selection and body pose used by vision"))

VCM_IMAGE = register(TableSchema("vcm", "image", (
    scalar("select", "", "camera of this image: 0 top, 1 bottom"),
    scalar("count", "", "images processed since start"),
    scalar("time", "s", "capture time of this image"),
    array("headAngles", 2, "rad", "head yaw, pitch at capture"),
    scalar("fps", "Hz", "vision frame rate"),
    scalar("horizonA", "px", "horizon row in labelA"),
    scalar("horizonB", "px", "horizon row in labelB"),
    array("horizonDir", 4, "px", "horizon in labelA: left end (column, row), right end (column, row)"),
    scalar("width", "px", "width of the image in yuyv (640 top, 320 bottom); labelA is width/2"),
    scalar("height", "px", "height of the image in yuyv (480 top, 240 bottom); labelA is height/2"),
    scalar("scaleB", "", "labelA to labelB downscale factor (labelB is labelA / scaleB)"),
    scalar("learn_lut", "", "1 requests colour-table learning"),
    array("fovTL", 2, "m", "top-left image corner projected on the ground (x, y)"),
    array("fovTR", 2, "m", "top-right image corner projected on the ground (x, y)"),
    array("fovBL", 2, "m", "bottom-left image corner projected on the ground (x, y)"),
    array("fovBR", 2, "m", "bottom-right image corner projected on the ground (x, y)"),
    array("fovC", 2, "m", "image centre projected on the ground (x, y)"),
    buffer("yuyv", YUYV_BYTES, "YUYV 4:2:2 frame (Y0 U Y1 V per pixel pair), first 2*width*height bytes, row-major"),
    buffer("labelA", LABEL_A_BYTES, "label image A (one label per pixel pair, every other row), "
           "first (width/2)*(height/2) bytes, row-major"),
    buffer("labelB", LABEL_B_BYTES, "label image B (OR over scaleB x scaleB blocks of labelA), "
           "first (width/2/scaleB)*(height/2/scaleB) bytes, row-major"),
), "the last processed image: metadata and its raw buffers (yuyv, labelA, labelB)"))

VCM_BALL = register(TableSchema("vcm", "ball", (
    scalar("detect", "", "1 if the ball was seen in the last image"),
    array("centroid", 2, "px", "ball centre in labelA (column, row)"),
    array("v", 4, "m", "ball position relative to the body (x, y, z, 1)"),
    scalar("r", "m", "distance to the ball"),
    scalar("dr", "m", "distance uncertainty"),
    scalar("da", "rad", "bearing uncertainty"),
    scalar("axisMajor", "px", "ball blob major axis"),
    scalar("axisMinor", "px", "ball blob minor axis"),
), "ball detection of the last image"))

MAX_LINES = 12  # UPenn's max_line_num: the per-line arrays of vcm.line hold this many lines
LINE_LABELS = tuple(f"line{i + 1}" for i in range(MAX_LINES))

VCM_GOAL = register(TableSchema("vcm", "goal", (
    scalar("detect", "", "1 if a goal post was seen in the last image"),
    scalar("color", "", "label bit of the posts seen (2 yellow; both goals are yellow in 2013)"),
    scalar("type", "", "0 unknown single post, 1 left post, 2 right post, 3 both posts"),
    array("v1", 4, "m", "first post's foot relative to the body (x, y, z, 1)"),
    array("v2", 4, "m", "second post's foot relative to the body (x, y, z, 1); 0 for one post"),
    array("postBoundingBox1", 4, "px", "first post's box in labelA (x0, x1, y0, y1)"),
    array("postBoundingBox2", 4, "px", "second post's box in labelA (x0, x1, y0, y1); 0 for one post"),
    array("postCentroid1", 2, "px", "first post's centroid in labelA (column, row)"),
    array("postCentroid2", 2, "px", "second post's centroid in labelA (column, row)"),
    array("postAxis1", 2, "px", "first post's blob axes in labelA (major, minor)"),
    array("postAxis2", 2, "px", "second post's blob axes in labelA (major, minor)"),
    scalar("postOrientation1", "rad", "first post's blob orientation in the image"),
    scalar("postOrientation2", "rad", "second post's blob orientation in the image"),
), "goal post detection of the last image"))

VCM_LINE = register(TableSchema("vcm", "line", (
    scalar("detect", "", "1 if at least one field line was seen in the last image"),
    scalar("nLines", "", f"number of lines in the arrays (at most {MAX_LINES})"),
    array("v1x", MAX_LINES, "m", "x of each line's first end relative to the body", labels=LINE_LABELS),
    array("v1y", MAX_LINES, "m", "y of each line's first end relative to the body", labels=LINE_LABELS),
    array("v2x", MAX_LINES, "m", "x of each line's second end relative to the body", labels=LINE_LABELS),
    array("v2y", MAX_LINES, "m", "y of each line's second end relative to the body", labels=LINE_LABELS),
    array("endpoint11", MAX_LINES, "px", "labelA column of each line's first end", labels=LINE_LABELS),
    array("endpoint12", MAX_LINES, "px", "labelA row of each line's first end", labels=LINE_LABELS),
    array("endpoint21", MAX_LINES, "px", "labelA column of each line's second end", labels=LINE_LABELS),
    array("endpoint22", MAX_LINES, "px", "labelA row of each line's second end", labels=LINE_LABELS),
    array("lengths", MAX_LINES, "m", "ground length of each line (not in UPenn)", labels=LINE_LABELS),
    array("angles", MAX_LINES, "rad", "ground direction of each line, in (-pi/2, pi/2] (not in UPenn)", labels=LINE_LABELS),
    array("v", 4, "m", "midpoint of the longest line relative to the body (x, y, z, 1)"),
    scalar("angle", "rad", "direction of the longest line on the ground (atan2 of its end-to-end vector)"),
), "field line detection of the last image"))

VCM_CORNER = register(TableSchema("vcm", "corner", (
    scalar("detect", "", "1 if a line corner was seen in the last image"),
    scalar("type", "", "1 L corner, 2 T corner"),
    array("vc0", 4, "px", "corner vertex in labelA (column, row, 0, 0)"),
    array("v10", 4, "px", "far end of the corner's first line in labelA (column, row, 0, 0)"),
    array("v20", 4, "px", "far end of the corner's second line in labelA (column, row, 0, 0)"),
    array("v", 4, "m", "corner vertex relative to the body (x, y, z, 1)"),
    array("v1", 4, "m", "far end of the first line relative to the body (x, y, z, 1)"),
    array("v2", 4, "m", "far end of the second line relative to the body (x, y, z, 1)"),
), "line corner (L/T) detection of the last image"))

VCM_SPOT = register(TableSchema("vcm", "spot", (
    scalar("detect", "", "1 if the penalty spot was seen in the last image"),
    scalar("color", "", "label bit of the spot (16 white)"),
    array("v", 4, "m", "spot position relative to the body (x, y, z, 1)"),
    array("bboxB", 4, "px", "spot box in labelB (x0, x1, y0, y1)"),
    array("centroid", 2, "px", "spot centre in labelA (column, row)"),
), "penalty spot detection of the last image"))

STATUS_TEXT = 256

VCM_STATUS = register(TableSchema("vcm", "status", (
    scalar("oracle", "", "perception source of the percept tables: 0 vision, 1 oracle (ground truth)"),
    text("source", FSM_STATE_WIDTH, "perception source: vision or oracle"),
    scalar("time", "s", "capture time of the last processed frame"),
    scalar("frames", "", "frames processed since start"),
    scalar("skipped", "", "frames skipped as bad input (e.g. truncated)"),
    scalar("errors", "", "detector runs that raised (that frame's table was cleared)"),
    text("lastError", STATUS_TEXT, "last detector error: detector, exception and message"),
    text("colortable", STATUS_TEXT, "colortable in use (path), or none (all-zero table)"),
    text("message", STATUS_TEXT, "last warning: a skipped frame, a refused colortable, a missing detector"),
), "Touchline addition: the cognition loop's health (UPenn logs these to vcm.debug.message)"))

# ---- wcm: world model -------------------------------------------------------------------------------

WCM_ROBOT = register(TableSchema("wcm", "robot", (
    array("pose", 3, "m, m, rad", "estimated field pose x, y, heading (the pose filter's estimate)"),
    array("poseStd", 3, "m, m, rad", "spread of the particles around the estimate: std of x, y, heading"),
    array("poseCov", 3, "m^2", "position covariance of the estimate: xx, yy, xy"),
    array("uTorso", 3, "m, m, rad", "torso pose in the walk frame"),
    scalar("battery_level", "0..1", "battery charge as reported to teammates"),
    scalar("is_fall_down", "", "1 while fallen"),
    scalar("time", "s", "time of the last world update"),
    scalar("penalty", "", "1 while penalised"),
    array("odomScale", 3, "", "odometry scale factors x, y, heading"),
    array("team_ball", 3, "m, m, s", "team-shared ball estimate x, y and its age"),
    scalar("team_ball_score", "0..1", "confidence of the team ball (runtime/team: 1 - prod(1 - w) over the "
           "observations that agree, w from each one's age and distance; 0 none)"),
    scalar("flipped", "", "1: team play asks the world model to mirror the pose filter (x, y -> -x, -y, a -> a + pi) "
           "on its next update, which clears it (UPenn 2015 wcm.robot.flipped)"),
), "robot pose and status (ground truth, UPenn's gps fields, is in dcm.gps: simulation only)"))

MAX_PARTICLES = 1000  # wcm.particle arrays hold up to this many; `n` says how many are in use

WCM_PARTICLE = register(TableSchema("wcm", "particle", (
    scalar("n", "", f"number of particles in use (the first n entries; at most {MAX_PARTICLES})"),
    array("x", MAX_PARTICLES, "m", "particle field x"),
    array("y", MAX_PARTICLES, "m", "particle field y"),
    array("a", MAX_PARTICLES, "rad", "particle heading"),
    array("w", MAX_PARTICLES, "", "particle log-weight (0 = best)"),
    array("pxx", MAX_PARTICLES, "m^2", "position covariance xx of each hypothesis (the paper's filter; 0 for particles)"),
    array("pyy", MAX_PARTICLES, "m^2", "position covariance yy of each hypothesis (0 for particles)"),
    array("pxy", MAX_PARTICLES, "m^2", "position covariance xy of each hypothesis (0 for particles)"),
), "the pose filter's particles (or the paper's filter's hypotheses: heading, position mean and covariance)"))

WCM_BALL = register(TableSchema("wcm", "ball", (
    scalar("x", "m", "ball x relative to the robot"),
    scalar("y", "m", "ball y relative to the robot"),
    scalar("t", "s", "time the ball was last seen"),
    scalar("velx", "m/s", "ball velocity x relative to the robot"),
    scalar("vely", "m/s", "ball velocity y relative to the robot"),
    scalar("dodge", "", "1 if the goalie should dive for the ball"),
    scalar("locked_on", "", "1 while the ball is tracked steadily"),
    scalar("p", "0..1", "ball filter confidence"),
    array("v_inf", 2, "m", "predicted resting point of the ball relative to the robot (x, y)"),
    # ---- Touchline additions: the same estimate in the field frame (through the pose estimate)
    array("field", 2, "m", "ball position in the field frame"),
    array("fieldVel", 2, "m/s", "ball velocity in the field frame"),
    array("std", 2, "m", "position uncertainty of the estimate (robot frame x, y)"),
    scalar("age", "s", "time since the ball was last seen"),
), "filtered ball estimate"))

WCM_GOAL = register(TableSchema("wcm", "goal", (
    scalar("t", "s", "time a goal post was last seen"),
    array("attack", 3, "m, m, rad", "attacked goal centre in the field frame (x, y, 0)"),
    array("defend", 3, "m, m, rad", "defended goal centre in the field frame (x, y, 0)"),
    scalar("attack_bearing", "rad", "bearing of the attacked goal centre from the robot"),
    scalar("attack_angle", "rad", "field direction from the robot to the attacked goal centre"),
    scalar("defend_angle", "rad", "field direction from the robot to the defended goal centre"),
    array("attack_post1", 2, "m", "attacked goal's left post (seen from the field) in the field frame"),
    array("attack_post2", 2, "m", "attacked goal's right post in the field frame"),
    scalar("attack_angle2", "rad", "bearing of the attacked goal centre from the ball (field frame)"),
    scalar("daPost2", "rad", "angle the attacked goal's posts span seen from the ball"),
    # ---- Touchline additions
    scalar("defend_bearing", "rad", "bearing of the defended goal centre from the robot"),
    scalar("attack_distance", "m", "distance from the robot to the attacked goal centre"),
    scalar("defend_distance", "m", "distance from the robot to the defended goal centre"),
    scalar("ball_attack_bearing", "rad", "bearing of the attacked goal from the ball, relative to the robot's heading"),
    scalar("since_post", "s", "time since a goal post was last seen"),
    scalar("since_corner", "s", "time since a line corner was last seen"),
    scalar("since_line", "s", "time since a field line was last seen"),
    scalar("since_ball", "s", "time since the ball was last seen"),
), "goals as the world model sees them (from the pose estimate and the team's side)"))

WCM_STATUS = register(TableSchema("wcm", "status", (
    text("filter", FSM_STATE_WIDTH, "pose filter in use"),
    text("mode", FSM_STATE_WIDTH, "what the filter does now: sidelines, placement, tracking, ..."),
    scalar("updates", "", "world updates since start"),
    scalar("observations", "", "landmark observations used since start"),
    scalar("dropped", "", "detections dropped as bad input (NaN, absurd range or height)"),
    scalar("resets", "", "filter re-initialisations since start (game state, fall, kidnap, NaN)"),
    text("lastReset", STATUS_TEXT, "why and when the filter last re-initialised"),
    scalar("resamples", "", "resampling steps since start"),
    scalar("ess", "0..1", "effective sample size of the particles as a share of their number"),
    scalar("agreement", "0..1", "how well recent observations fit the estimate (low: lost or kidnapped)"),
    scalar("injections", "", "times particles were injected because the observations stopped agreeing"),
    scalar("odomJumps", "", "odometry jumps ignored (the walk was restarted)"),
    scalar("flips", "", "pose filter mirrored on team play's request (wcm.robot.flipped)"),
), "Touchline addition: the world model's health and what it is doing"))

# ---- gcm: game state --------------------------------------------------------------------------------

GCM_GAME = register(TableSchema("gcm", "game", (
    scalar("state", "", "game state: 0 initial, 1 ready, 2 set, 3 playing, 4 finished"),
    scalar("nplayers", "", "players per team"),
    scalar("kickoff", "", "1 if our team has the kick-off"),
    scalar("half", "", "1 first half, 2 second half"),
    array("penalty", NUM_PLAYERS, "", "penalty code of each of our players (0 none)"),
    array("opponent_penalty", NUM_PLAYERS, "", "penalty code of each opponent player (0 none)"),
    scalar("time_remaining", "s", "time left in the half"),
    scalar("last_update", "s", "time of the last GameController packet"),
    scalar("paused", "", "1 while the game is paused"),
    scalar("gc_latency", "s", "age of the last GameController packet"),
    scalar("tm_latency", "s", "age of the last team message"),
    scalar("our_score", "", "goals scored by our team"),
    scalar("opponent_score", "", "goals scored by the opponents"),
    scalar("message_budget", "", "team messages our team may still send this game (v18; 65535: no "
           "budget; -1: not told, v7 or no packet yet)"),
), "GameController state as seen by this robot"))

GCM_TEAM = register(TableSchema("gcm", "team", (
    scalar("number", "", "team number"),
    scalar("player_id", "", "player number (1 = goalie)"),
    scalar("color", "", "team colour: 0 blue, 1 red"),
    scalar("role", "", "role: 0 goalie, 1 attacker, 2 defender, 3 supporter"),
    scalar("forced_role", "", "1 if the role is fixed by the operator"),
    array("task_state", 2, "", "team task state"),
    array("target", 3, "m, m, rad", "target pose from team play"),
    array("balltarget", 3, "m", "ball target from team play"),
), "team identity and role"))

GCM_FSM = register(TableSchema("gcm", "fsm", (
    text("body_state", FSM_STATE_WIDTH, "current BodyFSM state"),
    text("head_state", FSM_STATE_WIDTH, "current HeadFSM state"),
    text("motion_state", FSM_STATE_WIDTH, "current Motion state"),
    text("game_state", FSM_STATE_WIDTH, "current GameFSM state"),
    # ---- Touchline additions (runtime/fsm.py): when each state began and the last transition taken
    *(f for m, title in (("game", "GameFSM"), ("body", "BodyFSM"), ("head", "HeadFSM")) for f in (
        scalar(f"{m}_since", "s", f"robot time the current {title} state was entered"),
        scalar(f"{m}_count", "", f"{title} transitions since start"),
        text(f"{m}_last", FSM_LAST_WIDTH, f"last {title} transition: from -event-> to, with its trigger values"),
    )),
), "current state of each state machine"))

# ---- mcm: motion ------------------------------------------------------------------------------------

MCM_WALK = register(TableSchema("mcm", "walk", (
    array("bodyOffset", 3, "m, m, rad", "torso offset from the feet midpoint"),
    scalar("tStep", "s", "step period"),
    scalar("bodyHeight", "m", "torso height"),
    scalar("stepHeight", "m", "foot lift height"),
    scalar("footY", "m", "lateral foot offset from the torso"),
    scalar("supportX", "m", "ZMP support point x offset"),
    scalar("supportY", "m", "ZMP support point y offset"),
    array("uLeft", 3, "m, m, rad", "left foot pose in the walk frame"),
    array("uRight", 3, "m, m, rad", "right foot pose in the walk frame"),
    scalar("footXComp", "m", "foot x compensation"),
    scalar("kickXComp", "m", "kick x compensation"),
    scalar("headPitchBiasComp", "rad", "head pitch bias compensation"),
    scalar("stillTime", "s", "time since the walk last moved"),
    scalar("isMoving", "", "1 while walking"),
    scalar("isCarrying", "", "1 while carrying an object"),
    array("bodyCarryOffset", 3, "m, m, rad", "torso offset while carrying"),
    scalar("isFallDown", "", "1 while fallen"),
    scalar("isSearching", "", "1 while the head is searching"),
    # ---- Touchline additions: what the walk tuner plots (runtime/motion/walk.py writes them)
    scalar("time", "s", "robot time of this walk update"),
    scalar("active", "", "1 while the walk is stepping (0 standing)"),
    scalar("stopRequest", "", "0 none, 1 feet-together step next, 2 last step running"),
    array("velCommand", 3, "m/s, m/s, rad/s", "commanded velocity x, y, turn after clamping to the limits"),
    array("velCurrent", 3, "m/s, m/s, rad/s", "velocity of the current step (rate-limited toward velCommand)"),
    scalar("supportLeg", "", "0 left support, 1 right support"),
    scalar("phase", "0..1", "phase of the current step"),
    scalar("stepCount", "", "steps since start"),
    scalar("stepStartTime", "s", "robot time the current step began"),
    array("uTorso", 3, "m, m, rad", "torso (planned COM) pose in the walk frame"),
    array("uSupport", 3, "m, m, rad", "support point (ZMP target) of the current step"),
    array("zmp", 2, "m", "planned ZMP now, walk frame x, y"),
    array("com", 2, "m", "planned centre of mass now, walk frame x, y"),
    array("uTorso1", 3, "m, m, rad", "torso pose at the start of the step"),
    array("uTorso2", 3, "m, m, rad", "torso pose at the end of the step"),
    scalar("zLeft", "m", "left foot lift"),
    scalar("zRight", "m", "right foot lift"),
    array("gyro", 2, "rad/s", "roll and pitch rate rotated into the support foot frame"),
    scalar("ankleShiftX", "rad", "IMU feedback on the support ankle pitch"),
    scalar("ankleShiftY", "rad", "IMU feedback on the support ankle roll"),
    scalar("kneeShiftX", "rad", "IMU feedback on the support knee"),
    scalar("hipShiftY", "rad", "IMU feedback on the support hip roll"),
    scalar("armShiftX", "rad", "IMU feedback on the shoulder pitch"),
    scalar("armShiftY", "rad", "IMU feedback on the shoulder roll"),
    scalar("hipPitchAngleShift", "rad", "torso-pitch feedback on the support hip pitch"),
    scalar("hipRollAngleShift", "rad", "torso-roll feedback on the support hip roll"),
    scalar("hipRollComp", "rad", "hip-roll compensation applied now (signed, on the support hip)"),
    array("supportMod", 2, "m", "support-point modulation of the current step x, y"),
    array("stepAdjust", 2, "m", "swing-foot target shift of the current step from the torso lean x, y"),
    scalar("kickType", "", "walk-kick: -1 none, 0 front left, 1 front right, 2 side left, 3 side right"),
    scalar("kickStep", "", "step of the walk-kick sequence running (0 none)"),
    array("uFoot", 3, "m, m, rad", "feet midpoint in the walk frame (UPenn get_odometry)"),
    array("odometry", 3, "m, m, rad", "feet-midpoint odometry since start, scaled by odomScale"),
    array("odomScale", 3, "", "odometry calibration factors x, y, turn in use"),
    scalar("paramsVersion", "", "walk parameter set in use (counts accepted changes)"),
    scalar("paramsPending", "", "1 while an accepted change waits for the next step"),
    scalar("paramsRejected", "", "number of refused parameter changes"),
    text("paramsMessage", 160, "last parameter-change result"),
), "walk engine state"))

MCM_MOTION = register(TableSchema("mcm", "motion", (
    scalar("fall_check", "", "1 enables fall detection (behaviour sets 0 e.g. in gameSet)"),
    text("state", FSM_STATE_WIDTH, "motion state: relax, sit, stance, walk, kick, dive, falling, standup, play"),
    scalar("state_time", "s", "time since the motion state was entered"),
    text("request", FSM_STATE_WIDTH, "last state requested by behaviour or the dashboard"),
    text("keyframe", FSM_STATE_WIDTH, "keyframe motion playing or last played"),
    scalar("frame", "", "1-based frame being interpolated (0 = none)"),
    scalar("frames", "", "number of frames of the keyframe motion"),
    scalar("phase", "0..1", "progress within the current frame"),
    scalar("progress", "0..1", "progress through the whole keyframe motion"),
    scalar("playing", "", "1 while a keyframe motion plays"),
    scalar("is_fallen", "", "1 from fall detection until the robot stands again"),
    scalar("fall_count", "", "falls detected since start"),
    scalar("fall_angle", "rad", "tilt that counts as a fall: max(|roll|, |pitch - bodyTilt|)"),
    scalar("tilt", "rad", "current max(|roll|, |pitch - bodyTilt|)"),
    scalar("standup_tries", "", "get-up attempts since the last fall"),
    scalar("standup_count", "", "successful get-ups since start"),
), "motion state machine and keyframe player"))

MCM_US = register(TableSchema("mcm", "us", (
    array("left", 10, "m", "left sonar readings, newest first (one per filter step: every 10th tick)"),
    array("right", 10, "m", "right sonar readings, newest first"),
    array("obstacles", 2, "0..10", "filtered obstacle count left, right: +0.5 per reading < 0.28 m, "
          "-1 per reading > 0.50 m (UPenn UltraSound.lua)"),
    array("free", 2, "", "1 where the side's count is 0 (nothing near), left, right"),
    array("dSum", 2, "m", "change of the reading over the 10 kept (newest - oldest) left, right: < 0 approaching"),
    array("distance", 2, "m", "latest reading left, right"),
), "sonar obstacle filter (runtime/behaviour/sonar.py), run by the body FSM"))

# The tables a robot's platform and runtime create for it by default.
ROBOT_TABLES: tuple[str, ...] = tuple(TABLES)

# ---- gcm.control: the GameController receiver's own counters (Touchline addition) -------------------
# runtime/gamecontroller/receiver.py writes it; appended after ROBOT_TABLES was taken, so added to it here.

GCM_CONTROL = register(TableSchema("gcm", "control", (
    text("mode", FSM_STATE_WIDTH, "where gcm.game comes from: gamecontroller, fallback (buttons; none "
         "heard for stale_s or never) or buttons (no network: UPenn's Webots mode)"),
    scalar("heard", "", "1 while a GameController packet for our team arrived in the last stale_s"),
    scalar("version", "", "control protocol version last heard: 0 none, 7 (2013) or 18"),
    scalar("received", "", "datagrams read from the GameController port since start"),
    scalar("accepted", "", "packets applied (right header, size, version and our team number in it)"),
    scalar("ignored_size", "", "datagrams ignored: wrong length for their version, or truncated"),
    scalar("ignored_header", "", "datagrams ignored: header is not RGme"),
    scalar("ignored_version", "", "datagrams ignored: protocol version other than 7 and 18"),
    scalar("ignored_team", "", "packets ignored: our team number is in neither team"),
    scalar("errors", "", "network failures and packets with impossible values, e.g. state 9 (counted, never raised)"),
    text("last_ignored", FSM_LAST_WIDTH, "why the last datagram was ignored, and its sender"),
    text("last_source", FSM_STATE_WIDTH, "host:port of the GameController last heard"),
    scalar("packet_number", "", "v18 packetNumber of the last packet (0 for v7)"),
    scalar("gc_state", "", "state as sent: 0 initial .. 4 finished, 5 standby (gcm.game.state shows "
           "standby as initial)"),
    scalar("game_phase", "", "v7 secondaryState / v18 gamePhase: 0 normal, 1 shoot-out, 2 overtime, 3 timeout"),
    scalar("set_play", "", "v18 setPlay: 0 none, 1 goal kick, 2 pushing free kick, 3 corner, 4 kick-in, 5 penalty kick"),
    scalar("kicking_team", "", "as sent: v7 kick-off colour (2 drop ball) / v18 team number (255 none)"),
    scalar("secondary_time", "s", "v18 secondaryTime (ready time, set-play timer)"),
    scalar("team_index", "", "our place in the packet's teams: 0 or 1 (-1 before the first packet)"),
    scalar("penalty", "", "this robot's penalty code (0 none; 15 manual, as set by the chest button)"),
    scalar("penalty_secs", "s", "this robot's secsTillUnpenalised"),
    scalar("return_version", "", "return packets sent in version 1 (to v7) or 4 (to v18); 0 none yet"),
    scalar("returns_sent", "", "return packets sent since start"),
    scalar("button_presses", "", "chest button presses seen (rising edges)"),
    scalar("bumper_left", "", "both-left-bumper presses seen (rising edges): team colour toggles in initial"),
    scalar("bumper_right", "", "both-right-bumper presses seen (rising edges): kick-off toggles in initial"),
    scalar("lost", "", "times the GameController went silent for stale_s after being heard"),
), "Touchline addition: the GameController receiver's mode, what it heard and ignored, and what it sent"))

ROBOT_TABLES = ROBOT_TABLES + (GCM_CONTROL.key,)

# ---- wcm.team: team play (runtime/team/team.py), UPenn's four fields plus the team-mate view ---------
# index i of the [NUM_PLAYERS] arrays = player number i + 1; the robot's own entry holds its own data.

PL = tuple(f"player{i + 1}" for i in range(NUM_PLAYERS))

WCM_TEAM = register(TableSchema("wcm", "team", (
    scalar("attacker_eta", "s", "ETA of the team's attacker as this robot computed it (1e6 = none)"),
    scalar("defender_eta", "s", "ETA of the team's defender (1e6 = none)"),
    scalar("supporter_eta", "s", "ETA of the team's supporter (1e6 = none)"),
    scalar("goalie_alive", "", "1 while the goalie's messages are fresh and it is not penalised"),
    array("attacker_pose", 3, "m, m, rad", "pose of the team's attacker (field frame)"),
    array("defender_pose", 3, "m, m, rad", "pose of the team's defender"),
    array("supporter_pose", 3, "m, m, rad", "pose of the team's supporter"),
    array("goalie_pose", 3, "m, m, rad", "pose of the team's goalie"),
    array("mate_age", NUM_PLAYERS, "s", "time since that mate's data was sent (-1 never heard; own entry 0)", labels=PL),
    array("mate_role", NUM_PLAYERS, "", "role the mate announced: 0 goalie, 1 attacker, 2 defender, 3 supporter, "
          "4 defender two (-1 unknown)", labels=PL),
    array("mate_x", NUM_PLAYERS, "m", "the mate's pose estimate x (field frame)", labels=PL),
    array("mate_y", NUM_PLAYERS, "m", "the mate's pose estimate y", labels=PL),
    array("mate_a", NUM_PLAYERS, "rad", "the mate's pose estimate heading", labels=PL),
    array("mate_ball_x", NUM_PLAYERS, "m", "the mate's ball x (field frame)", labels=PL),
    array("mate_ball_y", NUM_PLAYERS, "m", "the mate's ball y (field frame)", labels=PL),
    array("mate_ball_age", NUM_PLAYERS, "s", "age of the mate's ball now (-1 none)", labels=PL),
    array("mate_eta", NUM_PLAYERS, "s", "the mate's ETA to the ball by `formula` (1e6 = infinite)", labels=PL),
    array("mate_fallen", NUM_PLAYERS, "", "1 if the mate said it is fallen", labels=PL),
    array("mate_penalised", NUM_PLAYERS, "", "1 if the mate said it is penalised", labels=PL),
    array("mate_confused", NUM_PLAYERS, "", "1 if the mate said it is confused", labels=PL),
    scalar("confused", "", "1 while this robot is confused (fell near the centre: its pose may be mirrored)"),
    scalar("confused_since", "s", "when this robot became confused (0 never)"),
    scalar("flips", "", "flip corrections requested (goalie's ball said the pose was mirrored)"),
    scalar("role_changes", "", "times this robot's role changed"),
    scalar("sent", "", "team messages sent"),
    scalar("send_interval", "s", "time between this robot's messages now (longer than 1 / send_rate_hz when "
           "the GameController's message budget must last the game)"),
    scalar("held_back", "", "messages not sent to save the team's message budget"),
    scalar("received", "", "team messages accepted from team-mates"),
    scalar("dropped_size", "", "datagrams dropped: longer than 128 bytes"),
    scalar("dropped_malformed", "", "datagrams dropped: wrong size, magic, version, checksum or values"),
    scalar("dropped_team", "", "messages dropped: another team's number"),
    scalar("dropped_own", "", "messages dropped: our own player number, not our own message (a number clash)"),
    scalar("own_echoes", "", "our own messages heard back (broadcast): ignored, not counted as drops"),
    scalar("dropped_stale", "", "messages dropped: older than the last one of that mate (reordered)"),
    scalar("formula", "", "ETA formula in use: 2013 or 2015"),
    scalar("eta", "s", "this robot's own ETA (1e6 = infinite)"),
    scalar("time", "s", "time of the last team update"),
    text("last_dropped", FSM_LAST_WIDTH, "why the last datagram was dropped, and its sender"),
), "team play: roles by ETA, the team-mates' last messages and their ages, confusion and flips"))

ROBOT_TABLES = ROBOT_TABLES + (WCM_TEAM.key,)

# ---- pcm: the simulator's process status (for `touchline top`) ----------------------------------------

PCM_MAX_ROBOTS = 16  # rows of pcm.procs: a 5 v 5 game has 10 robots
PCM_PROCS = register(TableSchema("pcm", "procs", (
    scalar("time", "s", "wall-clock time (Unix) of this status"),
    scalar("tick", "", "the simulator's tick count"),
    scalar("tickRate", "Hz", "simulator ticks per wall second over the last interval"),
    scalar("rtf", "", "real-time factor over the last interval (simulated s per wall s)"),
    scalar("cpu", "%", "the simulator process's CPU use over the last interval (100 = one core)"),
    scalar("nRobots", "", "rows in use"),
    text("robots", 192, "the rows' robot ids, comma separated"),
    array("pid", PCM_MAX_ROBOTS, "", "pid of the process running the robot (0 none)"),
    array("ticks", PCM_MAX_ROBOTS, "", "ticks the robot answered"),
    array("misses", PCM_MAX_ROBOTS, "", "ticks the robot missed (slow-robot policy skip)"),
    array("lag", PCM_MAX_ROBOTS, "s", "time from releasing the robot's last tick to its answer"),
    array("frames", PCM_MAX_ROBOTS, "", "cognition frames the robot was given"),
    array("fps", PCM_MAX_ROBOTS, "Hz", "cognition frames per wall second over the last interval"),
    array("tps", PCM_MAX_ROBOTS, "Hz", "ticks answered per wall second over the last interval"),
    array("cpuPct", PCM_MAX_ROBOTS, "%", "its process's CPU use over the last interval (100 = one core)"),
    array("state", PCM_MAX_ROBOTS, "", "0 ok, 1 late (no answer for over 0.5 s), 2 hung, 3 crashed"),
), "process mode: the simulator's view of every robot process, about once a second (robot name sim)"))
