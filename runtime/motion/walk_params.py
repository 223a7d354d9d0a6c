"""Walk parameters (configs/walk/*.toml): schema, loading, and live changes on a walking robot.

One section per group (timing, geometry, limits, support, imu, compensation); field names are
the UPennalizers' (shared/reference/upenn-runtime.md §4.1) where they exist, each description says
how it maps. Units are SI except angles meant for people (deg); velocities are per second, not per
step as in UPenn (UPenn value per step = ours × tStep). Every field carries a unit, a range, a
description and its group, so the walk tuner can be generated from `WalkParams.model_json_schema()`.

Live changes: `apply_changes(params, {"tStep": 0.3, "geometry.footY": 0.05})` returns the new
parameter set or raises `ConfigError` naming each bad key and its allowed range; the walk swaps
parameters only at the start of a step (`Walk.request_params`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field, model_validator

from runtime.config import ConfigError, Strict, load_config, validate_data

PROJECT_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_WALK_CONFIG = PROJECT_ROOT / "configs" / "walk" / "default.toml"

GROUPS = ("timing", "geometry", "limits", "support", "imu", "compensation")
GROUP_TITLES = {"timing": "timing", "geometry": "geometry", "limits": "limits", "support": "zmp/support",
                "imu": "imu feedback", "compensation": "compensation"}


def _p(lo: float, hi: float, unit: str, group: str, desc: str):
    return Field(..., ge=lo, le=hi, description=desc, json_schema_extra={"unit": unit, "group": group})


class Timing(Strict):
    tStep: float = _p(0.15, 1.0, "s", "timing", "step period (UPenn tStep, same unit; 0.26 s in FastStable, 0.40 s in its Sidestep variant)")
    tZmp: float = _p(0.05, 0.40, "s", "timing", "LIPM time constant sqrt(z/g) (UPenn tZmp)")
    phSingle1: float = _p(0.0, 0.45, "", "timing", "step phase where single support starts (UPenn phSingle[1])")
    phSingle2: float = _p(0.55, 1.0, "", "timing", "step phase where single support ends (UPenn phSingle[2])")
    tSwingLead: float = _p(-0.15, 0.15, "s", "timing", "swing-foot trajectory shifted this much ahead of (< 0: behind) the step plan, because the loaded support leg's servos lag more than the swing leg's (not in UPenn)")
    tLiftLead: float = _p(-0.15, 0.15, "s", "timing", "for fast forward steps (see liftLeadVel0/1) the swing foot's lift (vertical trajectory) is shifted this much ahead of (< 0: behind) the step plan instead of tSwingLead; above tSwingLead the foot is off the carpet before it moves forward, so a long step does not scuff (not in UPenn)")
    liftLeadVel0: float = _p(0.0, 0.6, "m/s", "timing", "forward speed (of the step being planned) up to which the lift keeps tSwingLead (not in UPenn)")
    liftLeadVel1: float = _p(0.0, 0.6, "m/s", "timing", "forward speed from which the lift uses tLiftLead; between liftLeadVel0 and this the lead blends linearly (not in UPenn)")
    tStepWalkKick: float = _p(0.15, 1.0, "s", "timing", "step period of walk-kick steps (UPenn tStepWalkKick, = tStep there)")
    tStepSideKick: float = _p(0.15, 1.5, "s", "timing", "period of the side-kick step (UPenn tStepSideKick, 0.70 s)")


class Geometry(Strict):
    bodyHeight: float = _p(0.25, 0.33, "m", "geometry", "torso-frame height above the soles (UPenn bodyHeight)")
    bodyTilt: float = _p(-10.0, 20.0, "deg", "geometry", "torso pitch, forward positive (UPenn bodyTilt, in rad there)")
    footX: float = _p(-0.05, 0.05, "m", "geometry", "torso offset behind the feet centre (UPenn footX: torso at uTorso − footX)")
    footY: float = _p(0.035, 0.08, "m", "geometry", "half the distance between the feet (UPenn footY)")
    stepHeight: float = _p(0.0, 0.05, "m", "geometry", "swing-foot lift (UPenn stepHeight)")
    armShoulderPitch: float = _p(60.0, 120.0, "deg", "geometry", "shoulder pitch while walking (UPenn qLArm[1], right arm the same)")
    armShoulderRoll: float = _p(0.0, 40.0, "deg", "geometry", "shoulder roll outward (UPenn qLArm[2]; right arm mirrored)")
    armElbowYaw: float = _p(-119.0, 0.0, "deg", "geometry", "left elbow yaw (UPenn qLArm[3]; right arm mirrored)")
    armElbowRoll: float = _p(-88.0, -2.0, "deg", "geometry", "left elbow roll (UPenn qLArm[4]; right arm mirrored)")
    walkKickVel1: float = _p(0.0, 0.10, "m", "geometry", "forward length of the support step before a front walk-kick (UPenn walkKickVel[1], 0.03 m)")
    walkKickVel2: float = _p(0.0, 0.12, "m", "geometry", "forward length of the kicking step, measured from the support foot (UPenn walkKickVel[2], 0.04 m)")
    walkKickOvershoot: float = _p(1.0, 3.0, "", "geometry", "front kick: the kicking foot's progress along its step is s + (this − 1)·sin(π·s) for swing fraction s, a forward overshoot that returns at landing (UPenn: progress up to 1.5·s in the first half, hard-coded 1.5)")
    walkKickHeightFactor: float = _p(1.0, 4.0, "", "geometry", "step-height multiplier for the kicking step (UPenn walkKickHeightFactor, 1.5)")
    sideKickX: float = _p(0.0, 0.12, "m", "geometry", "side kick: kicking foot ahead of the support foot, both at the outward waypoint and at the end of the inward sweep (UPenn sideKickVel2[1] and sideKickVel3[1], 0.09 m)")
    sideKickOut: float = _p(0.0, 0.08, "m", "geometry", "side kick: the foot first swings this far outside the normal foot width (outward before forward, so it passes outside the ball), then sweeps inward (UPenn sideKickVel2[2], 0.05 m)")
    sideKickIn: float = _p(-0.04, 0.04, "m", "geometry", "side kick: the inward sweep ends this far outside the normal foot width (< 0: inside; below −0.01 m the soles would overlap) (UPenn sideKickVel3[2], −0.02 m)")


class Limits(Strict):
    velLimitXBack: float = _p(-0.5, 0.0, "m/s", "limits", "most backward speed (UPenn velLimitX[1] per step = this × tStep)")
    velLimitXFwd: float = _p(0.0, 0.6, "m/s", "limits", "most forward speed (UPenn velLimitX[2] per step = this × tStep)")
    velLimitY: float = _p(0.0, 0.4, "m/s", "limits", "largest sideways speed either way (UPenn velLimitY per step = this × tStep)")
    velLimitA: float = _p(0.0, 4.0, "rad/s", "limits", "largest turn rate either way (UPenn velLimitA per step = this × tStep)")
    velDeltaX: float = _p(0.001, 1.0, "m/s", "limits", "largest change of forward speed per step (UPenn velDelta[1] per step / tStep)")
    velDeltaY: float = _p(0.001, 1.0, "m/s", "limits", "largest change of sideways speed per step (UPenn velDelta[2] per step / tStep)")
    velDeltaA: float = _p(0.001, 4.0, "rad/s", "limits", "largest change of turn rate per step (UPenn velDelta[3] per step / tStep)")
    stanceLimitXBack: float = _p(-0.2, 0.0, "m", "limits", "swing foot x relative to the support foot, lowest (UPenn stanceLimitX[1])")
    stanceLimitXFwd: float = _p(0.0, 0.2, "m", "limits", "swing foot x relative to the support foot, highest (UPenn stanceLimitX[2])")
    stanceLimitYMin: float = _p(0.06, 0.2, "m", "limits", "narrowest foot separation (UPenn stanceLimitY[1])")
    stanceLimitYMax: float = _p(0.08, 0.3, "m", "limits", "widest foot separation (UPenn stanceLimitY[2])")
    stanceLimitA: float = _p(0.0, 80.0, "deg", "limits", "largest outward yaw between the feet; never inward (UPenn stanceLimitA[2], 40°); with tStep it caps turning at about stanceLimitA / (2·tStep). The shared HipYawPitch motor makes this yaw (about 43° of it for 70°) and must sweep it every step: at 70° and tStep 0.34 it already runs at its no-load speed (4.16 rad/s), so more than 80° buys nothing")
    stanceLimitMarginY: float = _p(0.0, 0.05, "m", "limits", "width margin of the turning rule (UPenn stanceLimitMarginY)")
    footSizeX: float = _p(0.0, 0.12, "m", "limits", "toe/heel half-length in the turning width rule (UPenn footSizeX[2])")


class Support(Strict):
    supportX: float = _p(-0.05, 0.08, "m", "support", "ZMP/torso point ahead of the foot centre (UPenn supportX)")
    supportY: float = _p(-0.03, 0.05, "m", "support", "ZMP point outward from the foot centre (UPenn supportY)")
    supportFront: float = _p(-0.05, 0.05, "m", "support", "extra support x when walking fast forward (UPenn supportFront)")
    supportFrontVel: float = _p(0.0, 0.6, "m/s", "support", "forward speed above which supportFront applies (UPenn: 0.06 m/step)")
    supportBack: float = _p(-0.05, 0.05, "m", "support", "extra support x when walking backward (UPenn supportBack)")
    supportSideX: float = _p(-0.05, 0.05, "m", "support", "extra support x when side-stepping (UPenn supportSideX)")
    supportSideY: float = _p(-0.05, 0.05, "m", "support", "extra support y when side-stepping (UPenn supportSideY)")
    supportSideVel: float = _p(0.0, 0.4, "m/s", "support", "sideways speed above which supportSide applies (UPenn: 0.015 m/step)")
    walkKickSupportModX: float = _p(-0.08, 0.08, "m", "support", "support x shift during walk-kick steps (UPenn walkKickSupportMod[·][1])")
    walkKickSupportModY: float = _p(-0.05, 0.05, "m", "support", "support y shift during walk-kick steps (UPenn walkKickSupportMod[·][2])")
    walkKickShiftFactor: float = _p(0.5, 1.0, "", "support", "torso share over the support foot at the end of the kick's support step (UPenn 0.7)")


def _imu(name: str, what: str):
    """The four fields of a UPenn IMU tuple {alpha, gain, deadband, max} for one feedback channel."""
    return {
        f"{name}_alpha": (float, _p(0.0, 1.0, "", "imu", f"{what}: low-pass factor per 10 ms tick ({name}[1])")),
        f"{name}_gain": (float, _p(-1.0, 1.0, "s", "imu",
                                   f"{what}: rad of joint shift per rad/s of gyro ({name}[2]: UPenn gain·gyroFactor·180/π, "
                                   "sign flipped to our right-handed gyro)")),
        f"{name}_deadband": (float, _p(0.0, 10.0, "deg", "imu", f"{what}: dead zone of the shift ({name}[3])")),
        f"{name}_max": (float, _p(0.0, 30.0, "deg", "imu", f"{what}: largest shift ({name}[4])")),
    }


def _imu_model():
    from pydantic import create_model

    fields: dict[str, Any] = {}
    for name, what in (("ankleImuParamX", "ankle pitch from the pitch rate"),
                       ("kneeImuParamX", "knee from the pitch rate"),
                       ("ankleImuParamY", "ankle roll from the roll rate"),
                       ("hipImuParamY", "hip roll from the roll rate"),
                       ("armImuParamX", "shoulder pitch from the pitch rate"),
                       ("armImuParamY", "shoulder roll from the roll rate")):
        fields.update(_imu(name, what))
    fields["hipPitchAngleGain"] = (float, _p(-2.0, 2.0, "", "imu", "support hip pitch shift per rad of torso pitch error "
                                          "(fused IMU angle minus bodyTilt) to keep the torso upright (not in UPenn; 0 = off)"))
    fields["hipRollAngleGain"] = (float, _p(-2.0, 2.0, "", "imu", "support hip roll shift per rad of torso roll (not in UPenn; 0 = off)"))
    fields["angleFeedbackMax"] = (float, _p(0.0, 30.0, "deg", "imu", "largest shift from the two torso-angle terms"))
    fields["stepAdjustGainX"] = (float, _p(-3.0, 3.0, "", "imu", "next swing-foot x shift per m of torso lean (COM height × pitch, "
                                        "averaged over the step, bias removed) (not in UPenn; 0 = off)"))
    fields["stepAdjustGainY"] = (float, _p(-3.0, 3.0, "", "imu", "next swing-foot y shift per m of sideways torso lean (not in UPenn; 0 = off)"))
    fields["stepAdjustMax"] = (float, _p(0.0, 0.08, "m", "imu", "largest step adjustment from the lean"))
    fields["standImuFeedback"] = (bool, Field(..., description="apply knee and ankle-pitch feedback on both legs while standing "
                                              "(UPenn does when the walk is not active)",
                                              json_schema_extra={"unit": "", "group": "imu"}))
    return create_model("ImuFeedback", __base__=Strict, **fields)


ImuFeedback = _imu_model()


class Compensation(Strict):
    hipRollCompensation: float = _p(0.0, 10.0, "deg", "compensation", "added to the support hip roll in single support (UPenn hipRollCompensation)")
    ankleRollCompensation: float = _p(0.0, 10.0, "deg", "compensation", "added to the support ankle roll in single support (not in UPenn; 0 = off)")
    kickXComp: float = _p(-0.05, 0.05, "m", "compensation", "torso x shift during walk-kicks (UPenn kickXComp)")
    hardnessSupport: float = _p(0.0, 1.0, "0..1", "compensation", "support-leg stiffness (UPenn hardnessSupport)")
    hardnessSwing: float = _p(0.0, 1.0, "0..1", "compensation", "swing-leg stiffness (UPenn hardnessSwing)")
    hardnessArm: float = _p(0.0, 1.0, "0..1", "compensation", "arm stiffness (UPenn hardnessArm)")
    odomScaleX: float = _p(0.5, 1.5, "", "compensation", "odometry calibration, forward (UPenn odomScale[1])")
    odomScaleY: float = _p(0.5, 1.5, "", "compensation", "odometry calibration, sideways (UPenn odomScale[2])")
    odomScaleA: float = _p(0.5, 1.5, "", "compensation", "odometry calibration, turning (UPenn odomScale[3])")


class WalkParams(Strict):
    timing: Timing
    geometry: Geometry
    limits: Limits
    support: Support
    imu: ImuFeedback  # type: ignore[valid-type]
    compensation: Compensation

    @model_validator(mode="after")
    def _consistent(self) -> "WalkParams":
        lim = self.limits
        if lim.stanceLimitYMin >= lim.stanceLimitYMax:
            raise ValueError(f"limits.stanceLimitYMin ({lim.stanceLimitYMin}) must be below "
                             f"limits.stanceLimitYMax ({lim.stanceLimitYMax})")
        if not lim.stanceLimitYMin <= 2 * self.geometry.footY <= lim.stanceLimitYMax:
            raise ValueError(f"2·geometry.footY ({2 * self.geometry.footY:.3f} m) must lie within "
                             f"limits.stanceLimitY [{lim.stanceLimitYMin}, {lim.stanceLimitYMax}]")
        return self


def field_index() -> dict[str, tuple[str, str]]:
    """Each parameter name -> (group, name); names are unique across groups."""
    out: dict[str, tuple[str, str]] = {}
    for group in GROUPS:
        for name in WalkParams.model_fields[group].annotation.model_fields:
            out[name] = (group, name)
    return out


def load_walk_params(path: str | Path = DEFAULT_WALK_CONFIG) -> WalkParams:
    return load_config(path, WalkParams)


def apply_changes(params: WalkParams, changes: dict[str, Any], source: str = "walk parameter change") -> WalkParams:
    """A new parameter set with `changes` applied ({"tStep": 0.3} or {"timing.tStep": 0.3}).

    Raises ConfigError (naming each bad key, its allowed range and unit) and leaves `params`
    untouched if any change is unknown or out of range.
    """
    index = field_index()
    data = params.model_dump()
    unknown = []
    for key, value in changes.items():
        group, _, name = key.rpartition(".")
        if not group:
            if name not in index:
                unknown.append(key)
                continue
            group = index[name][0]
        if group not in data or name not in data[group]:
            unknown.append(key)
            continue
        data[group][name] = value
    if unknown:
        raise ConfigError(f"{source}: unknown walk parameter(s) {', '.join(unknown)}; "
                          f"known: {', '.join(sorted(index))}")
    return validate_data(WalkParams, data, source)


def schema_for_tuner() -> list[dict[str, Any]]:
    """One row per parameter: key, group, unit, range, description (what the tuner shows)."""
    from runtime.config import range_of, unit_of

    rows = []
    for group in GROUPS:
        model = WalkParams.model_fields[group].annotation
        for name, field in model.model_fields.items():
            rows.append({"key": f"{group}.{name}", "group": GROUP_TITLES[group], "unit": unit_of(field),
                         "range": range_of(field), "description": field.description or ""})
    return rows
