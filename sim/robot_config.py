"""Schema of configs/robot/*.toml: the simulated NAO's servo, sensor and camera parameters."""
from __future__ import annotations

from pathlib import Path

from typing import Annotated, Literal

from pydantic import Field

from runtime.config import Strict, joint_angles_model, load_config, set_fields

JointAnglesDeg = joint_angles_model()

PROJECT_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_ROBOT_CONFIG = PROJECT_ROOT / "configs" / "robot" / "nao.toml"


def _f(lo, hi, unit, desc):
    """A required parameter: the TOML file is where its value lives, so a missing key is an error."""
    return Field(..., ge=lo, le=hi, description=desc, json_schema_extra={"unit": unit})


class Servo(Strict):
    delay_ms: float = _f(0.0, 200.0, "ms", "command-to-motor delay (rounded to physics substeps)")
    kp_legs_nm_per_rad: float = _f(0.0, 500.0, "N·m/rad", "leg position gain at stiffness 1")
    kp_arms_nm_per_rad: float = _f(0.0, 500.0, "N·m/rad", "arm position gain at stiffness 1")
    kp_head_nm_per_rad: float = _f(0.0, 500.0, "N·m/rad", "head position gain at stiffness 1")
    kv_nm_s_per_rad: float = _f(0.0, 20.0, "N·m·s/rad", "servo damping at stiffness 1")
    torque_limit: Literal["motor", "urdf"] = Field(..., description=(
        "motor: stall torque × gear efficiency, falling linearly to 0 at the no-load speed while the "
        "motor drives (a DC motor's torque-speed line); urdf: the URDF effort, flat"))
    gear_efficiency: float = _f(0.1, 1.0, "", "share of the motor's torque that reaches the joint")
    torque_limit_scale: float = _f(0.1, 10.0, "", "multiplies the torque limit")
    velocity_limit_scale: float = _f(0.1, 10.0, "", "multiplies the URDF joint velocities")


class Imu(Strict):
    gyro_noise_rad_s: float = _f(0.0, 1.0, "rad/s", "white noise on each gyro axis")
    acc_noise_m_s2: float = _f(0.0, 5.0, "m/s²", "white noise on each accelerometer axis")


class Sonar(Strict):
    min_range_m: float = _f(0.0, 1.0, "m", "closer echoes read as this")
    max_range_m: float = _f(0.5, 10.0, "m", "reading when nothing is in range")


class Battery(Strict):
    runtime_min: float = _f(1.0, 1000.0, "min", "full to empty at nominal motor current")
    idle_current_a: float = _f(0.0, 10.0, "A", "current drawn by the computer and sensors")


def _ctl(default, lo, hi, unit, desc):
    """A camera control: optional, UPenn's 2013 value (Config_NaoV4_Camera.lua) is the default."""
    return Field(default, ge=lo, le=hi, description=desc, json_schema_extra={"unit": unit})


Gain = Annotated[float, Field(ge=0.25, le=4.0)]


class CameraSettings(Strict):
    """V4L2-like controls of one head camera (sim/camera_model.py applies them to the render).

    The defaults are UPenn's 2013 settings and the neutral point: at them the camera delivers
    the rendered image (plus sensor noise); every control acts relative to its default. Auto
    exposure is off, as UPenn ran it; the top camera's flips are not modelled (the renderer gives
    upright images)."""
    exposure: int = _ctl(150, 1, 1000, "100 µs", (
        "exposure time in V4L2 exposure_absolute units of 100 µs (150 = 15 ms; B-Human quote 14 ms "
        "for the NAO V4's MT9M114); the signal is proportional to exposure × gain and clips at 255"))
    gain: int = _ctl(113, 0, 255, "V4L2 units", "analogue gain, linear in its units (226 = twice 113); 0 is black")
    brightness: int = _ctl(89, 0, 255, "DN", "black level: Y moves by (brightness − 89) digital numbers")
    contrast: int = _ctl(64, 0, 255, "V4L2 units", "Y scales around mid-grey 128 by contrast / 64")
    saturation: int = _ctl(215, 0, 255, "V4L2 units", "U and V scale around 128 by saturation / 215")
    hue: float = _ctl(0.0, -180.0, 180.0, "deg", "rotates (U, V) about 128; positive turns blue towards red")
    sharpness: int = _ctl(160, 0, 255, "V4L2 units", (
        "unsharp mask on Y (Gaussian σ 1 px) of amount (sharpness − 160) / 160; 0 blurs"))
    auto_white_balance: bool = Field(False, description=(
        "grey-world white balance per frame (R, G, B means made equal); replaces white_balance_rgb"))
    white_balance_rgb: tuple[Gain, Gain, Gain] = Field((1.0, 1.0, 1.0), description=(
        "manual white balance: R, G, B gains applied before the YUV conversion (with exposure × gain)"),
        json_schema_extra={"unit": ""})
    noise_y_dn: float = _ctl(1.5, 0.0, 50.0, "DN", "sensor noise: standard deviation of each Y sample")
    noise_uv_dn: float = _ctl(1.0, 0.0, 50.0, "DN", "sensor noise: standard deviation of each U and V sample")


class Cameras(Strict):
    top_width: int = _f(16, 1920, "px", "top camera image width")
    top_height: int = _f(12, 1440, "px", "top camera image height")
    bottom_width: int = _f(16, 1920, "px", "bottom camera image width")
    bottom_height: int = _f(12, 1440, "px", "bottom camera image height")
    fov_y_deg: float = _f(10.0, 120.0, "deg", "vertical field of view (60.97 deg horizontal at 4:3)")
    top: CameraSettings = Field(default_factory=CameraSettings, description="top camera controls ([cameras.top])")
    bottom: CameraSettings = Field(default_factory=CameraSettings,
                                   description="bottom camera controls ([cameras.bottom])")

    def settings(self, name: str) -> CameraSettings:
        return self.top if name == "top" else self.bottom

    def size(self, name: str) -> tuple[int, int]:
        """(width, height) of the `top` or `bottom` camera."""
        return (self.top_width, self.top_height) if name == "top" else (self.bottom_width, self.bottom_height)


class RobotConfig(Strict):
    servo: Servo
    imu: Imu
    sonar: Sonar
    battery: Battery
    cameras: Cameras
    stand_pose_deg: JointAnglesDeg = Field(  # type: ignore[valid-type]
        ..., description="standing joint angles; joints left out are 0"
    )

    def stand_pose(self) -> dict[str, float]:
        return set_fields(self.stand_pose_deg)


def load_robot_config(path: str | Path = DEFAULT_ROBOT_CONFIG) -> RobotConfig:
    return load_config(path, RobotConfig)
