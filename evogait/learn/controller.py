"""A trained gait as a controller that runs without the training stack: the actor as ONNX
(onnxruntime), the reference generator of Algorithm 1 rebuilt from its exported state, and
Eq. (10)'s residual action on top, one control period per ``step``. Neither torch nor PyBullet is
imported.

An exported folder (``study.export.export_controller``) holds ``controller.json`` (this module's
``MANIFEST``) and the actor's ONNX file; the manifest names the run, the actor's SHA-256, the
observation's layout and scaling, the action's scale, the joint limits, the PD gains and the
control period, and the reference generator's state (its configuration, the evolved v_a, the CPG
parameters and the RBFN's weights and bias, which the controller checks against its own fit).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from evogait.gait.reference import ReferenceConfig, ReferenceGenerator
from evogait.sim.robot import NUM_JOINTS, get_robot

MANIFEST = "controller.json"
FORMAT = "evogait-controller/1"
"""The manifest's format; a folder of another format is refused."""
MANIFEST_KEYS = (
    "format",
    "run_id",
    "profile",
    "seed",
    "policy_sha256",
    "actor",
    "observation",
    "action",
    "joints",
    "pd",
    "control_period_s",
    "reference",
)
"""The manifest's keys, every one required."""
RBFN_TOLERANCE = 1e-9
"""How far the rebuilt reference's RBFN may differ from the exported weights and bias [m]."""


class ControllerError(ValueError):
    """An exported folder that cannot be run: missing, corrupt or inconsistent; the message
    names the file and what is wrong."""


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_manifest(folder: str | Path) -> dict[str, Any]:
    """The manifest of an exported folder, checked: its format, every key, the actor's file and
    its SHA-256."""
    folder = Path(folder)
    path = folder / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise ControllerError(f"{path} does not exist: not an exported controller") from None
    except (OSError, ValueError) as e:
        raise ControllerError(f"{path} is not readable JSON ({e})") from None
    if not isinstance(manifest, dict):
        raise ControllerError(f"{path} holds no manifest object")
    if manifest.get("format") != FORMAT:
        raise ControllerError(
            f"{path}: format {manifest.get('format')!r}, this code runs {FORMAT!r}"
        )
    missing = [k for k in MANIFEST_KEYS if k not in manifest]
    if missing:
        raise ControllerError(f"{path} lacks {missing} (a manifest has {list(MANIFEST_KEYS)})")
    actor = folder / str(manifest["actor"].get("file", ""))
    if not actor.is_file():
        raise ControllerError(f"{path} names the actor {actor.name!r}, which is not in {folder}")
    if file_sha256(actor) != manifest["actor"].get("sha256"):
        raise ControllerError(f"{actor} does not match the SHA-256 that {path} records")
    return manifest


class Controller:
    """Steps an exported controller: ``reset()`` at the standing pose, then per control period
    ``step(observation)`` → the 12 joint targets for the PD law, in joint order [rad].

    ``observation`` is the scaled vector the environment gives the policy; ``observation()``
    builds it from raw measurements, block by block (the manifest's layout and units)."""

    def __init__(self, folder: str | Path):
        import onnxruntime

        folder = Path(folder)
        self.manifest = read_manifest(folder)
        m = self.manifest
        layout = m["observation"]["layout"]
        self.layout = [(str(name), int(size), float(scale)) for name, size, scale in layout]
        self.observation_dim = int(m["observation"]["dim"])
        self.clip = float(m["observation"]["clip"])
        self.action_scale_rad = float(m["action"]["scale_rad"])
        self.lower_rad = np.asarray(m["joints"]["lower_rad"], dtype=float)
        self.upper_rad = np.asarray(m["joints"]["upper_rad"], dtype=float)
        self.control_period_s = float(m["control_period_s"])
        if self.lower_rad.shape != (NUM_JOINTS,) or self.upper_rad.shape != (NUM_JOINTS,):
            raise ControllerError(f"{folder / MANIFEST}: joint limits are not {NUM_JOINTS} pairs")
        if sum(size for _, size, _ in self.layout) < self.observation_dim:
            raise ControllerError(f"{folder / MANIFEST}: the layout is shorter than its dim")
        self.reference = self._reference(m["reference"], folder / MANIFEST)
        actor = folder / m["actor"]["file"]
        try:
            self._session = onnxruntime.InferenceSession(
                str(actor), providers=["CPUExecutionProvider"]
            )
        except Exception as e:  # onnxruntime raises its own exception types
            raise ControllerError(f"{actor} is not a loadable ONNX model ({e})") from None
        self._input = self._session.get_inputs()[0].name
        self.reset()

    @staticmethod
    def _reference(state: Mapping[str, Any], path: Path) -> ReferenceGenerator:
        """The reference generator the run ended with, rebuilt; its RBFN must be the exported
        one (a different fit means this code is not the code the run was made with)."""
        try:
            reference = ReferenceGenerator.for_robot(
                get_robot(state["robot"]),
                ReferenceConfig.from_dict(state["config"]),
                np.asarray(state["parameters"], dtype=float),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise ControllerError(f"{path}: the reference's state is malformed ({e})") from None
        exported = state.get("rbfn", {})
        for name in ("weights", "bias"):
            ours = getattr(reference.network, name)
            theirs = np.asarray(exported.get(name, []), dtype=float)
            if theirs.shape != ours.shape or np.max(np.abs(theirs - ours)) > RBFN_TOLERANCE:
                raise ControllerError(
                    f"{path}: the RBFN {name} that this code fits differ from the exported ones"
                )
        return reference

    def reset(self) -> None:
        """The start of a walk: the reference at the start of its gait (standing, ramping in)."""
        self.reference.reset()

    def observation(self, blocks: Mapping[str, Any]) -> np.ndarray:
        """§3's observation from raw measurements: each block of the layout (name → values in
        the manifest's units) scaled and the whole clipped, as the environment does."""
        parts: list[np.ndarray] = []
        for name, size, scale in self.layout:
            if sum(p.size for p in parts) >= self.observation_dim:
                break
            values = np.asarray(blocks[name], dtype=float).reshape(-1)
            if values.shape != (size,):
                raise ValueError(
                    f"observation block {name!r} needs {size} values, got {values.size}"
                )
            parts.append(values * scale)
        observation = np.concatenate(parts)[: self.observation_dim]
        return np.clip(observation, -self.clip, self.clip).astype(np.float32)

    def action(self, observation: np.ndarray) -> np.ndarray:
        """The actor's deterministic action in [−1, 1]¹² for one observation."""
        x = np.asarray(observation, dtype=np.float32).reshape(1, -1)
        if x.shape[1] != self.observation_dim:
            raise ValueError(
                f"the observation needs {self.observation_dim} values, got {x.shape[1]}"
            )
        return self._session.run(None, {self._input: x})[0][0].astype(float)

    def step(self, observation: np.ndarray) -> np.ndarray:
        """Eq. (10): the reference's joint angles now plus the scaled action, within the joint
        limits; then the reference advances by one control period."""
        action = np.clip(self.action(observation), -1.0, 1.0)
        target = self.reference.joint_targets() + action * self.action_scale_rad
        self.reference.advance(self.control_period_s)
        return np.clip(target, self.lower_rad, self.upper_rad)
