"""Configuration: defaults < TOML file < environment (RESINHR_SECTION__KEY) < explicit overrides.

Each section is a pydantic model, so a wrong value is reported with its path and the reason.
Secrets (any field whose name contains key, token, secret or password) are masked when shown.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from resinhr.core.errors import ConfigError

ENV_PREFIX = "RESINHR_"
_SECRET_WORDS = ("key", "token", "secret", "password")

#: Lower-body joints held in their stance by default: NAO gestures while standing.
DEFAULT_FORBIDDEN = (
    "LHipYawPitch",
    "LHipRoll",
    "LHipPitch",
    "LKneePitch",
    "LAnklePitch",
    "LAnkleRoll",
    "RHipYawPitch",
    "RHipRoll",
    "RHipPitch",
    "RKneePitch",
    "RAnklePitch",
    "RAnkleRoll",
)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class RobotConfig(_Section):
    speed_safety_factor: float = Field(
        0.8,
        gt=0.0,
        le=1.0,
        description="fraction of the smaller of the URDF and V6-derived no-load speeds a plan may use",
    )
    motion_cycle_s: float = Field(0.02, gt=0.0, le=0.1, description="ALMotion's control period")


class VerifierConfig(_Section):
    sample_rate_hz: float = Field(100.0, ge=10.0, le=1000.0, description="rate of the curve checks")
    kinematic_rate_hz: float = Field(
        50.0, ge=5.0, le=1000.0, description="rate of the self-collision and balance checks"
    )
    max_acceleration: float = Field(
        80.0, gt=0.0, description="rad/s² on any joint (servo current limit; NAOqi documents none)"
    )
    max_jerk: float = Field(4000.0, gt=0.0, description="rad/s³ on any joint, inside a key interval")
    forbidden_joints: tuple[str, ...] = DEFAULT_FORBIDDEN
    forbidden_tolerance: float = Field(0.005, ge=0.0, description="rad a forbidden joint may deviate from its stance")
    pose_jump_tolerance: float = Field(
        0.02, ge=0.0, description="rad a segment's start may differ from the previous final pose"
    )
    min_duration_s: float = Field(0.1, gt=0.0)
    max_duration_s: float = Field(60.0, gt=0.0)
    max_keys_per_joint: int = Field(2000, ge=1)
    max_total_keys: int = Field(20000, ge=1)
    collision_margin_m: float = Field(0.005, ge=0.0, description="clearance required between capsules")
    balance_margin_m: float = Field(
        0.01, ge=0.0, description="distance the CoM projection must keep inside the support polygon"
    )
    range_margin: float = Field(0.0, ge=0.0, description="rad kept from each joint limit by the verifier")
    repair_range_margin: float = Field(0.02, ge=0.0, description="rad repair leaves inside each limit")

    @field_validator("forbidden_joints", mode="before")
    @classmethod
    def _split(cls, v: Any) -> Any:
        if isinstance(v, str):
            return tuple(s.strip() for s in v.split(",") if s.strip())
        return v


class SpeechConfig(_Section):
    tts: Literal["espeak", "naoqi"] = Field("espeak", description="speech backend")
    voice: str = Field("en-us", min_length=1, description="engine voice (espeak-ng voice name)")
    espeak_library: Literal["auto", "system", "wheel"] = Field(
        "auto", description="libespeak-ng to load: the system one when present (auto), or the wheel's"
    )
    naoqi_url: str = Field("tcp://127.0.0.1:9559", description="NAOqi endpoint for tts = naoqi")
    naoqi_timeout_s: float = Field(60.0, gt=0.0, description="longest wait for TextDone after say()")
    calibration_file: str | None = Field(
        None, description="duration-model fit to use (default: the user data dir, else the packaged fit)"
    )
    play_audio: bool = Field(False, description="play espeak-ng speech on the speakers (sounddevice)")


class TimingConfig(_Section):
    """Alignment (T = β·T̂, phase weights, primitives) and the run-time SyncMonitor."""

    beta_arousal: float = Field(
        -0.06, le=0.0, description="β change per 10 units of arousal (≤ 0: aroused speech, crisper gestures)"
    )
    beta_rate: float = Field(-0.2, le=0.0, description="β change per unit of speech rate above 1 (≤ 0)")
    beta_min: float = Field(0.9, ge=0.5, le=1.0, description="lower bound of β")
    beta_max: float = Field(1.1, ge=1.0, le=2.0, description="upper bound of β")
    primitive: Literal["minimum_jerk", "cubic", "bezier"] = Field(
        "bezier",
        description="trajectory primitive between keyframes (bezier: lowest jerk at the motion cycle, measured)",
    )
    subdivisions: int = Field(3, ge=1, le=8, description="Bezier pieces per key interval for minimum_jerk")
    preparation_syllables: float = Field(2.0, gt=0.0, description="speech a preparation phase covers")
    stroke_syllables: float = Field(1.0, gt=0.0, description="speech a stroke covers before its apex")
    retraction_syllables: float = Field(2.5, gt=0.0, description="speech a retraction phase covers")
    min_amplitude: float = Field(
        0.4, gt=0.0, le=1.0, description="smallest share of a gesture's excursion kept when speech leaves no time"
    )
    min_hold_s: float = Field(0.06, ge=0.0, description="shortest post-stroke hold kept when gestures crowd")
    epsilon_s: float = Field(0.04, gt=0.0, description="e_sync above which the monitor degrades (ε)")
    epsilon_large_s: float = Field(
        0.3, gt=0.0, description="drift above which remaining motion is simplified instead of resynchronized"
    )
    silence_timeout_s: float = Field(0.6, gt=0.0, description="no speech event this long past due: speech stalled")
    clock_jump_s: float = Field(0.1, gt=0.0, description="clock/robot disagreement read as a clock jump")
    switch_velocity: float = Field(
        0.4, gt=0.0, description="rad/s a joint may move at the instant a new timeline takes over"
    )
    simplify_amplitude: float = Field(0.5, gt=0.0, le=1.0, description="share of each stroke's excursion kept")
    min_rest_s: float = Field(0.6, gt=0.0, description="shortest return to rest")


class ResinConfig(_Section):
    robot: RobotConfig = RobotConfig()
    verifier: VerifierConfig = VerifierConfig()
    speech: SpeechConfig = SpeechConfig()
    timing: TimingConfig = TimingConfig()


def default_config_path() -> Path:
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "resinhr" / "config.toml"


def _deep_merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def _env_layer(environ: dict[str, str]) -> dict[str, Any]:
    layer: dict[str, Any] = {}
    for name, value in environ.items():
        if not name.startswith(ENV_PREFIX) or "__" not in name:
            continue
        path = name[len(ENV_PREFIX) :].lower().split("__")
        node = layer
        for part in path[:-1]:
            node = node.setdefault(part, {})
        node[path[-1]] = value
    return layer


def load_config(
    path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    environ: dict[str, str] | None = None,
) -> ResinConfig:
    """Resolve the configuration. ``path`` None means $RESINHR_CONFIG or the user config file if any."""
    env = dict(os.environ if environ is None else environ)
    data: dict[str, Any] = {}
    chosen = Path(path) if path is not None else None
    if chosen is None and env.get("RESINHR_CONFIG"):
        chosen = Path(env["RESINHR_CONFIG"])
    if chosen is None and default_config_path().is_file():
        chosen = default_config_path()
    if chosen is not None:
        try:
            data = tomllib.loads(chosen.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"config file {chosen} does not exist", "create it or unset RESINHR_CONFIG") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise ConfigError(f"config file {chosen} is not valid TOML: {e}", "fix the file") from None
    data = _deep_merge(data, _env_layer(env))
    data = _deep_merge(data, overrides or {})
    try:
        return ResinConfig.model_validate(data)
    except ValidationError as e:
        first = e.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise ConfigError(
            f"invalid configuration value at {where}: {first['msg']}",
            f"check the TOML file, the {ENV_PREFIX}{where.upper().replace('.', '__')} variable or the flag",
        ) from None


def masked_dump(config: ResinConfig) -> dict[str, Any]:
    """The resolved config as plain data with secrets masked, for `resinhr config`."""

    def mask(node: Any, key: str = "") -> Any:
        if isinstance(node, dict):
            return {k: mask(v, k) for k, v in node.items()}
        if node and any(w in key.lower() for w in _SECRET_WORDS):
            return "****"
        return node

    return mask(config.model_dump(mode="json"))
