"""What a checkpoint holds of a learner, so that a run continues bit-identically: the policy and
optimizer weights with torch's random state (``learner.pt``), the filled part of the replay
buffer (``replay.npz``), and every random generator's state as JSON. ``trainer.Trainer``
composes these with the reference update's state (``reference_update.ReferenceUpdater``) into
one checkpoint folder; nothing here knows about runs or folders' layout beyond its own files.
"""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer

from evogait.store import CorruptRunError, read_arrays, write_arrays

LEARNER_FILE = "learner.pt"
REPLAY_FILE = "replay.npz"
BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
"""The replay buffer's arrays that a checkpoint keeps (their filled rows)."""


def save_learner(model, folder: Path) -> None:
    """The model's policy and optimizer states and torch's random state, into ``folder``."""
    torch.save(
        {
            "policy": model.policy.state_dict(),
            "actor_optimizer": model.actor.optimizer.state_dict(),
            "critic_optimizer": model.critic.optimizer.state_dict(),
            "torch_rng": torch.get_rng_state(),
        },
        folder / LEARNER_FILE,
    )


def load_learner(model, folder: Path) -> None:
    """``save_learner``'s states back into ``model`` and torch; a damaged file is a
    ``CorruptRunError`` naming it."""
    try:
        learner = torch.load(folder / LEARNER_FILE, weights_only=True)
    except (OSError, RuntimeError) as e:
        raise CorruptRunError(f"{folder / LEARNER_FILE} is unreadable ({e})") from None
    model.policy.load_state_dict(learner["policy"])
    model.actor.optimizer.load_state_dict(learner["actor_optimizer"])
    model.critic.optimizer.load_state_dict(learner["critic_optimizer"])
    torch.set_rng_state(learner["torch_rng"])


def save_buffer(buffer: ReplayBuffer, folder: Path) -> dict[str, Any]:
    """The buffer's filled rows into ``folder``; returns its position for the JSON state."""
    filled = buffer.buffer_size if buffer.full else buffer.pos
    write_arrays(
        folder / REPLAY_FILE, {name: getattr(buffer, name)[:filled] for name in BUFFER_ARRAYS}
    )
    return {"buffer_pos": buffer.pos, "buffer_full": buffer.full}


def load_buffer(buffer: ReplayBuffer, folder: Path, state: dict[str, Any]) -> None:
    """``save_buffer``'s rows and position back into ``buffer``."""
    for name, values in read_arrays(folder / REPLAY_FILE).items():
        getattr(buffer, name)[: len(values)] = values
    buffer.pos, buffer.full = state["buffer_pos"], state["buffer_full"]


def global_random_states() -> dict[str, Any]:
    """numpy's and Python's global random states as JSON (stable-baselines3 draws from them)."""
    name, keys, pos, has_gauss, cached = cast(tuple, np.random.get_state())  # noqa: NPY002
    version, internal, gauss = random.getstate()
    return {
        "numpy_global_rng": {
            "name": name,
            "keys": keys.tolist(),
            "pos": pos,
            "has_gauss": has_gauss,
            "cached": cached,
        },
        "python_rng": [version, list(internal), gauss],
    }


def load_global_random_states(state: dict[str, Any]) -> None:
    """``global_random_states``' states back into numpy and Python."""
    s = state["numpy_global_rng"]
    keys = np.array(s["keys"], dtype=np.uint32)
    np.random.set_state((s["name"], keys, s["pos"], s["has_gauss"], s["cached"]))  # noqa: NPY002
    version, internal, gauss = state["python_rng"]
    random.setstate((version, tuple(internal), gauss))
