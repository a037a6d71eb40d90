"""Soft actor-critic as stable-baselines3 computes it (Algorithm 3's learner, Table 4), with the
same gradient update written out by hand.

``FastSAC`` is a subclass of stable-baselines3's ``SAC``: its replay buffer, policies, action
sampling, callbacks, optimizers and state dicts are SB3's; only ``train()`` differs, and only in
how it computes SB3's losses' gradients:

- forward and backward passes of the MLPs are explicit matrix products on SB3's parameters
  (``_Mlp``), without autograd's graph, distribution objects or argument validation;
- the squashed Gaussian's log-density gradient is taken in closed form (Haarnoja et al. 2018,
  Appendix C): for u = μ + σ·ε, ∂/∂μ of the Gaussian term cancels and ∂/∂log σ = -1;
- the actor's loss is differentiated through the critics without their weight gradients (SB3
  computes them and then zeroes them), each sample only through the critic that is its minimum
  (the other critics' matrix products leave its row out), and only into the action's columns;
- every parameter's gradient is written once per step, in place into the buffer that
  ``gradients`` (``GradientBuffers``) gives it, so nothing is zeroed or allocated: by default
  the parameter's own ``.grad``; for §4.7's parallel agents their shared rows
  (``parallel.SharedGradients``), which the optimizers then step on the mean of;
- Adam is torch's fused kernel of the same rule, called directly (``FusedAdam.step_fused``), and
  the soft target update is SB3's two in-place operations on all weights at once (bit-identical
  to SB3's loop).

Random numbers are drawn in SB3's order (the replay sample from numpy's generator, then the
actor's noise ε for the batch, then for the next states, each as ``Normal.rsample`` draws it),
so from the same weights, buffer and seeds the parameters after hundreds of updates agree with
SB3's within float rounding (``tests/test_sac.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import torch
from stable_baselines3 import SAC
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN
from torch import nn

_HALF_LOG_2PI = math.log(math.sqrt(2 * math.pi))
_tanh_backward = torch.ops.aten.tanh_backward
"""grad · (1 - y²) for y = tanh(z), one fused kernel."""
_relu_backward = torch.ops.aten.threshold_backward


def _grad(parameter: torch.Tensor) -> torch.Tensor:
    """The buffer that ``GradientBuffers.expose`` gave ``parameter`` for its gradient."""
    return cast(torch.Tensor, parameter.grad)


class GradientBuffers:
    """Where ``FastSAC`` writes the gradients of an optimizer's parameters, and what their step
    then uses. Alone, each parameter's own ``.grad`` (allocated at first use); the parallel
    agents' (``parallel``) expose shared rows and replace them by the agents' mean."""

    def expose(self, parameters: list[torch.Tensor]) -> None:
        """Before the gradients of ``parameters`` are written: give each a ``.grad`` to be
        overwritten."""
        for parameter in parameters:
            if parameter.grad is None:
                parameter.grad = torch.empty_like(parameter)

    def average(self, parameters: list[torch.Tensor]) -> None:
        """After they are written: make each ``.grad`` the gradient to step on (alone, the
        learner's own)."""


class _Mlp:
    """An SB3 ``create_mlp`` network (linear layers, tanh or ReLU between them) evaluated and
    differentiated by hand on the module's own parameters."""

    def __init__(self, *nets: nn.Module):
        self.layers: list[nn.Linear] = []
        kinds = set()
        for net in nets:
            for module in net.modules():
                if isinstance(module, nn.Linear):
                    self.layers.append(module)
                elif isinstance(module, nn.Tanh | nn.ReLU):
                    kinds.add(type(module))
                elif not isinstance(module, nn.Sequential):
                    raise ValueError(f"no hand-written gradient for {type(module).__name__}")
        if len(kinds) > 1:
            raise ValueError(f"one activation expected, found {kinds}")
        self.tanh = kinds == {nn.Tanh}
        self.weights_t = [layer.weight.t() for layer in self.layers]
        """Transposed views of the weights, made once (they see the in-place updates)."""

    def forward(self, x: torch.Tensor, last_activated: bool = False) -> list[torch.Tensor]:
        """Every layer's output, the input first; hidden layers are activated, the last one only
        when ``last_activated`` (the actor's trunk ends in an activation)."""
        outputs = [x]
        for k, layer in enumerate(self.layers):
            z = torch.addmm(layer.bias, outputs[-1], self.weights_t[k])
            if k < len(self.layers) - 1 or last_activated:
                z = torch.tanh_(z) if self.tanh else torch.relu_(z)
            outputs.append(z)
        return outputs

    def backward(
        self,
        outputs: list[torch.Tensor],
        grad: torch.Tensor,
        last_activated: bool = False,
        weights: bool = True,
        input_columns: slice | None = None,
    ) -> torch.Tensor | None:
        """Back-propagate ``grad`` (of the last output); with ``weights`` write each
        parameter's gradient into its ``.grad``. Returns the gradient of the input's
        ``input_columns`` when they are given."""
        for k in range(len(self.layers) - 1, -1, -1):
            layer = self.layers[k]
            if k < len(self.layers) - 1 or last_activated:
                y = outputs[k + 1]
                grad = _tanh_backward(grad, y) if self.tanh else _relu_backward(grad, y, 0)
            if weights:
                torch.mm(grad.t(), outputs[k], out=_grad(layer.weight))
                torch.sum(grad, 0, out=_grad(layer.bias))
            if k > 0:
                grad = grad @ layer.weight
            elif input_columns is not None:
                return grad @ layer.weight[:, input_columns]
        return None


@dataclass
class _ActorPass:
    """The actor's forward pass over states then next states, kept for its backward pass."""

    trunk: list[torch.Tensor]
    raw_log_std: torch.Tensor
    std: torch.Tensor
    eps: torch.Tensor
    action: torch.Tensor
    log_prob: torch.Tensor


class FusedAdam(torch.optim.Adam):
    """torch's Adam on its fused kernel, also after loading a state saved by an unfused Adam
    (whose parameter groups would otherwise switch it back).

    ``step_fused()`` is ``step()`` without the Python around the kernel (state lookup, grouping
    by device, hooks): the same two calls ``step()`` ends in, on state lists gathered once."""

    def __init__(self, params: Any, **kwargs: Any):
        super().__init__(params, **{**kwargs, "fused": True, "foreach": None})
        self._state_lists: tuple[list[torch.Tensor], ...] | None = None

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        super().load_state_dict(state_dict)
        for group in self.param_groups:
            group.update(fused=True, foreach=None)
        self._state_lists = None

    def step_fused(self) -> None:
        """One Adam step of every parameter on its ``.grad``; ``step()`` itself for the first
        step (which creates the state) and for settings the kernel call below does not pass."""
        group = self.param_groups[0]
        plain = len(self.param_groups) == 1 and not (
            group["amsgrad"] or group["maximize"] or group["decoupled_weight_decay"]
        )
        if self._state_lists is None or not plain:
            self.step()
            if plain:
                states = [self.state[p] for p in group["params"]]
                self._state_lists = tuple(
                    [state[key] for state in states] for key in ("exp_avg", "exp_avg_sq", "step")
                )
            return
        exp_avgs, exp_avg_sqs, steps = self._state_lists
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(
            group["params"],
            [p.grad for p in group["params"]],
            exp_avgs,
            exp_avg_sqs,
            [],
            steps,
            lr=group["lr"],
            beta1=beta1,
            beta2=beta2,
            weight_decay=group["weight_decay"],
            eps=group["eps"],
            amsgrad=False,
            maximize=False,
        )


class FastSAC(SAC):
    """stable-baselines3's SAC whose ``train()`` computes SB3's update by hand (see the module
    docstring)."""

    def __init__(self, policy: Any, env: Any, **kwargs: Any):
        policy_kwargs = dict(kwargs.pop("policy_kwargs", None) or {})
        if policy_kwargs.get("optimizer_class", FusedAdam) is not FusedAdam:
            raise ValueError("FastSAC computes Adam's update with FusedAdam; no other optimizer")
        policy_kwargs["optimizer_class"] = FusedAdam
        self.gradients = GradientBuffers()
        """Where each optimizer's gradients are written and averaged (``parallel`` sets the
        agents' own)."""
        super().__init__(policy, env, policy_kwargs=policy_kwargs, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.use_sde:
            raise ValueError("FastSAC does not implement generalised state-dependent exploration")
        for extractor in (self.actor.features_extractor, self.critic.features_extractor):
            if not isinstance(extractor, FlattenExtractor):
                raise ValueError("FastSAC needs flat vector observations")
        self._trunk = _Mlp(self.actor.latent_pi)
        self._mean_head = cast(nn.Linear, self.actor.mu)
        self._log_std_head = cast(nn.Linear, self.actor.log_std)
        self._critics = [_Mlp(net) for net in self.critic.q_networks]
        self._targets = [_Mlp(net) for net in self.critic_target.q_networks]
        self._critic_parameters: list[torch.Tensor] = list(self.critic.parameters())
        self._actor_parameters: list[torch.Tensor] = list(self.actor.parameters())
        self._target_parameters: list[torch.Tensor] = list(self.critic_target.parameters())

    def _excluded_save_params(self) -> list[str]:
        """Not in a saved model: what ``_setup_model`` rebuilds, and the gradients' buffers."""
        built = ["_trunk", "_mean_head", "_log_std_head", "_critics", "_targets"]
        lists = ["_critic_parameters", "_actor_parameters", "_target_parameters"]
        return [*super()._excluded_save_params(), *built, *lists, "gradients"]

    # -- the actor: squashed Gaussian (SB3's SquashedDiagGaussianDistribution) -----------------
    def _act(self, obs: torch.Tensor, next_obs: torch.Tensor) -> _ActorPass:
        """Reparameterised actions a = tanh(μ + σ·ε) and their log-densities for the states and
        the next states in one pass (the actor does not change in between), ε drawn for the
        states first, as SB3 does; with what the backward pass needs."""
        trunk = self._trunk.forward(torch.cat([obs, next_obs]).float(), last_activated=True)
        h = trunk[-1]
        mean = torch.addmm(self._mean_head.bias, h, self._mean_head.weight.t())
        raw_log_std = torch.addmm(self._log_std_head.bias, h, self._log_std_head.weight.t())
        log_std = torch.clamp(raw_log_std, LOG_STD_MIN, LOG_STD_MAX)
        std = torch.exp(log_std)
        half = mean[: len(obs)]
        eps = torch.cat([torch.empty_like(half).normal_(), torch.empty_like(half).normal_()])
        u = mean + eps * std
        action = torch.tanh(u)
        gaussian = -((u - mean) ** 2) / (2 * std**2) - torch.log(std) - _HALF_LOG_2PI
        squash = torch.log(1 - action**2 + self.actor.action_dist.epsilon)
        log_prob = (gaussian.sum(1) - squash.sum(1)).reshape(-1, 1)
        return _ActorPass(trunk, raw_log_std, std, eps, action, log_prob)

    def _actor_backward(self, act: _ActorPass, grad_action, grad_log_prob) -> None:
        """Gradient of a loss with ∂/∂a = ``grad_action`` and ∂/∂log π = ``grad_log_prob``
        (per sample) into the actor's parameters."""
        n = len(grad_action)
        a, eps, std = act.action[:n], act.eps[:n], act.std[:n]
        squash_grad = 2 * a / (1 - a * a + self.actor.action_dist.epsilon)
        grad_u = _tanh_backward(torch.addcmul(grad_action, squash_grad, grad_log_prob), a)
        grad_mean = grad_u
        grad_log_std = torch.addcmul(-grad_log_prob, grad_u, eps * std)
        raw_log_std = act.raw_log_std[:n]
        grad_log_std = grad_log_std * ((raw_log_std >= LOG_STD_MIN) & (raw_log_std <= LOG_STD_MAX))
        trunk = [output[:n] for output in act.trunk]
        h = trunk[-1]
        for head, grad in ((self._mean_head, grad_mean), (self._log_std_head, grad_log_std)):
            torch.mm(grad.t(), h, out=_grad(head.weight))
            torch.sum(grad, 0, out=_grad(head.bias))
        grad_h = grad_mean @ self._mean_head.weight + grad_log_std @ self._log_std_head.weight
        self._trunk.backward(trunk, grad_h, last_activated=True)

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """SB3's ``SAC.train``: the same losses and random draws, gradients by hand."""
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        logged: dict[str, list[torch.Tensor]] = {
            "ent_coef": [],
            "actor_loss": [],
            "critic_loss": [],
            "ent_coef_loss": [],
        }
        with torch.no_grad():
            for gradient_step in range(gradient_steps):
                self._gradient_step(batch_size, logged)
                if gradient_step % self.target_update_interval == 0:
                    torch._foreach_mul_(self._target_parameters, 1 - self.tau)
                    torch._foreach_add_(
                        self._target_parameters, self._critic_parameters, alpha=self.tau
                    )
                    for stat, stat_target in zip(
                        self.batch_norm_stats, self.batch_norm_stats_target, strict=True
                    ):
                        stat_target.copy_(stat)
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, values in logged.items():
            if values:
                self.logger.record(f"train/{key}", torch.stack(values).mean().item())

    def _gradient_step(self, batch_size: int, logged: dict[str, list[torch.Tensor]]) -> None:
        data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
        discounts = data.discounts if data.discounts is not None else self.gamma
        n = len(data.rewards)
        act = self._act(data.observations, data.next_observations)
        action, next_action = act.action[:n], act.action[n:]
        log_prob, next_log_prob = act.log_prob[:n], act.log_prob[n:]
        if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
            ent_coef = torch.exp(self.log_ent_coef)
            assert isinstance(self.target_entropy, float)
            shifted = log_prob + self.target_entropy
            logged["ent_coef_loss"].append(-(self.log_ent_coef * shifted).mean())
            self.gradients.expose([self.log_ent_coef])
            torch.neg(shifted.mean(), out=_grad(self.log_ent_coef)[0])
            self._step(self.ent_coef_optimizer, [self.log_ent_coef])
        else:
            ent_coef = self.ent_coef_tensor
        logged["ent_coef"].append(ent_coef.reshape(()))

        next_input = torch.cat([data.next_observations.float(), next_action], dim=1)
        next_q = torch.cat([t.forward(next_input)[-1] for t in self._targets], dim=1)
        next_q = next_q.min(dim=1, keepdim=True).values - ent_coef * next_log_prob
        target_q = data.rewards + (1 - data.dones) * discounts * next_q

        # critics: L = 0.5 Σ_i mean (Q_i - y)²
        critic_input = torch.cat([data.observations.float(), data.actions], dim=1)
        critic_loss = torch.zeros(())
        self.gradients.expose(self._critic_parameters)
        for critic in self._critics:
            outputs = critic.forward(critic_input)
            error = outputs[-1] - target_q
            critic_loss = critic_loss + 0.5 * (error**2).mean()
            critic.backward(outputs, error / n)
        logged["critic_loss"].append(critic_loss)
        self._step(self.critic.optimizer, self._critic_parameters)

        # actor: L = mean(α log π(a|s) - min_i Q_i(s, a)), through the updated critics; each
        # sample's ∂L/∂a comes from its minimum critic alone, so each critic back-propagates
        # only the samples it is the minimum of
        pi_input = torch.cat([data.observations.float(), action], dim=1)
        pi_outputs = [critic.forward(pi_input) for critic in self._critics]
        q_pi = torch.cat([outputs[-1] for outputs in pi_outputs], dim=1)
        min_q, argmin = q_pi.min(dim=1)
        logged["actor_loss"].append((ent_coef * log_prob.squeeze(1) - min_q).mean())
        actions = slice(data.observations.shape[1], None)
        grad_action = torch.empty_like(action)
        for i, (critic, outputs) in enumerate(zip(self._critics, pi_outputs, strict=True)):
            rows = (argmin == i).nonzero().squeeze(1)
            grad = critic.backward(
                [output.index_select(0, rows) for output in outputs],
                torch.full((len(rows), 1), -1 / n),
                weights=False,
                input_columns=actions,
            )
            assert grad is not None
            grad_action.index_copy_(0, rows, grad)
        self.gradients.expose(self._actor_parameters)
        self._actor_backward(act, grad_action, ent_coef / n)
        self._step(self.actor.optimizer, self._actor_parameters)

    def _step(self, optimizer: torch.optim.Optimizer, parameters: list[torch.Tensor]) -> None:
        """The optimizer's step on ``parameters``' gradients, averaged over the parallel agents
        first when there are several (the entropy coefficient's optimizer is SB3's own Adam)."""
        self.gradients.average(parameters)
        if isinstance(optimizer, FusedAdam):
            optimizer.step_fused()
        else:
            optimizer.step()
