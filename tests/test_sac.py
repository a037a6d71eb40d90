"""``FastSAC`` computes stable-baselines3's SAC update: same weights after hundreds of updates."""

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import DummyVecEnv

from evogait.learn.sac import FastSAC, FusedAdam

UPDATES = 200
TOLERANCE = dict(rtol=1e-4, atol=5e-5)
"""Float rounding only: hand-written gradients and fused Adam round differently (observed
differences after 200-300 updates: ~1e-5 on weights of magnitude ~0.2)."""


class _Spaces(gym.Env):
    """A 49-D observation, 12-D action environment that is never stepped."""

    observation_space = spaces.Box(-10.0, 10.0, (49,), dtype=np.float32)
    action_space = spaces.Box(-1.0, 1.0, (12,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(49, dtype=np.float32), {}


def _model(cls, ent_coef="auto", **options):
    """Table 4's SAC (2 x 256 tanh, batch 256) on a full buffer of random transitions;
    ``options``: ``activation_fn``, ``n_critics``, ``net_arch``, ``target_update_interval``."""
    policy_kwargs = dict(net_arch=options.pop("net_arch", [256, 256]))
    policy_kwargs["activation_fn"] = options.pop("activation_fn", torch.nn.Tanh)
    policy_kwargs["n_critics"] = options.pop("n_critics", 2)
    model = cls(
        "MlpPolicy",
        DummyVecEnv([_Spaces]),
        buffer_size=2_000,
        batch_size=256,
        learning_starts=0,
        ent_coef=ent_coef,
        policy_kwargs=policy_kwargs,
        seed=0,
        device="cpu",
        **options,
    )
    buffer, rng = model.replay_buffer, np.random.default_rng(0)
    buffer.observations[:] = rng.normal(size=buffer.observations.shape)
    buffer.next_observations[:] = rng.normal(size=buffer.next_observations.shape)
    buffer.actions[:] = rng.uniform(-1, 1, buffer.actions.shape)
    buffer.rewards[:] = rng.normal(size=buffer.rewards.shape)
    buffer.dones[:] = (np.arange(buffer.buffer_size) % 50 == 49)[:, None]
    buffer.full = True
    model._setup_learn(1)
    return model


def _train(model, updates, seed):
    np.random.seed(seed)  # noqa: NPY002  (SB3 samples the batch from numpy's global generator)
    torch.manual_seed(seed)
    model.train(updates, model.batch_size)


VARIANTS = {
    "table4": {},
    "relu-3critics-3layers-target-every-2": dict(
        activation_fn=torch.nn.ReLU,
        n_critics=3,
        net_arch=[64, 64, 64],
        target_update_interval=2,
    ),
}
VARIANT_UPDATES = {"relu-3critics-3layers-target-every-2": 100}
"""Fewer updates where rounding can change a branch: with ReLU gates and the minimum of three
critics, a near tie decided one way by SB3 and the other by FastSAC moves the weights apart at
once. Under MKL's AVX2 kernels on an AMD processor (``evogait.cpu``) that happens between 100
and 200 updates: 4.5e-8 apart after 100, 1.1e-4 after 200 (2e-7 after 200 with MKL's default
kernels there)."""


@pytest.mark.parametrize(
    "ent_coef, variant",
    [(0.2, "table4"), ("auto", "table4"), ("auto", "relu-3critics-3layers-target-every-2")],
)
def test_fast_sac_resumed_from_sb3_follows_sb3(ent_coef, variant):
    """From an SB3 state part-way through training (weights, Adam moments, entropy
    coefficient), the same batches and noise give the same parameters."""
    torch.set_num_threads(1)
    options = VARIANTS[variant]
    reference, fast = _model(SAC, ent_coef, **options), _model(FastSAC, ent_coef, **options)
    _train(reference, 30, seed=1)
    start = {k: v.clone() for k, v in reference.policy.state_dict().items()}
    # as a checkpoint restores them: copies (a loaded optimizer state shares its tensors)
    fast.policy.load_state_dict(copy.deepcopy(reference.policy.state_dict()))
    for name in ("actor", "critic"):
        saved = copy.deepcopy(getattr(reference, name).optimizer.state_dict())
        getattr(fast, name).optimizer.load_state_dict(saved)
        assert all(g["fused"] for g in getattr(fast, name).optimizer.param_groups)
    if ent_coef == "auto":
        with torch.no_grad():
            fast.log_ent_coef.copy_(reference.log_ent_coef)
        saved = copy.deepcopy(reference.ent_coef_optimizer.state_dict())
        fast.ent_coef_optimizer.load_state_dict(saved)
    updates = VARIANT_UPDATES.get(variant, UPDATES)
    for model in (reference, fast):
        _train(model, updates, seed=2)
    expected, actual = reference.policy.state_dict(), fast.policy.state_dict()
    moved = max((expected[k] - start[k]).abs().max().item() for k in expected)
    assert moved > 100 * TOLERANCE["atol"], "the updates must move the weights"
    for name in expected:
        torch.testing.assert_close(actual[name], expected[name], **TOLERANCE, msg=name)
    assert fast._n_updates == updates
    assert fast.logger.name_to_value["train/critic_loss"] == pytest.approx(
        reference.logger.name_to_value["train/critic_loss"], rel=1e-3
    )


def test_the_target_critic_follows_the_critic_by_polyak_averaging():
    torch.set_num_threads(1)
    fast = _model(FastSAC, 0.2)
    _train(fast, 20, seed=3)
    before = {k: v.clone() for k, v in fast.critic_target.state_dict().items()}
    _train(fast, 1, seed=4)
    for name, value in fast.critic_target.state_dict().items():
        expected = (1 - fast.tau) * before[name] + fast.tau * fast.critic.state_dict()[name]
        torch.testing.assert_close(value, expected, rtol=0, atol=1e-7)


def test_the_direct_fused_adam_step_is_adams_step():
    """``step_fused`` gives ``step()``'s parameters bit for bit, also after a state is loaded."""
    torch.manual_seed(0)
    start = [torch.randn(8, 5), torch.randn(5)]
    params = {how: [torch.nn.Parameter(p.clone()) for p in start] for how in ("step", "fused")}
    optimizers = {how: FusedAdam(ps, lr=1e-2) for how, ps in params.items()}
    for k in range(6):
        grads = [torch.randn_like(p) for p in start]
        for how, optimizer in optimizers.items():
            for p, g in zip(params[how], grads, strict=True):
                p.grad = g.clone()
            optimizer.step() if how == "step" else optimizer.step_fused()
        if k == 2:
            saved = copy.deepcopy(optimizers["step"].state_dict())
            for optimizer in optimizers.values():
                optimizer.load_state_dict(copy.deepcopy(saved))
    for fused, stepped in zip(params["fused"], params["step"], strict=True):
        assert torch.equal(fused, stepped)
    states = [optimizer.state_dict()["state"] for optimizer in optimizers.values()]
    for fused, stepped in zip(states[1].values(), states[0].values(), strict=True):
        assert all(torch.equal(fused[key], stepped[key]) for key in ("step", "exp_avg_sq"))
