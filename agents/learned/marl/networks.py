"""Actor and critics of MAPPO / IPPO on the swarm env, as TorchRL modules.

Parameter sharing: one actor network for every robot, applied to each robot's local features
``("robots", "features")`` (:class:`~agents.learned.marl.features.LocalFeatures`, computed once
per env step by the :class:`~agents.learned.marl.envs.FeatureTransform` of the training env and
by :class:`~agents.learned.marl.policy.TorchRLPolicy` in the common loop). It is TorchRL's
``MultiAgentMLP(share_params=True, centralized=False)`` written as a plain ``MLP`` over the last
dimension, which is the same function but does not fix the number of robots, so a model also
runs on the firing robots of a tick (a flat [k, D] batch) in the common loop.

Actor: features -> MLP -> loc of a ``TanhNormal`` over the policy's action ``("robots",
"policy_action")`` in [-1, 1]^A, with a learned state-independent log-std per dimension
(as SB3's PPO). A = 3 ([x, y, rho], normalised as the env's action) with messages, A = 1
(x) without; :class:`ActionToEnv` then writes the env's ``("robots", "action")`` (y = +1,
rho = 0 for genome-only models). Residual init: loc_x = atanh(2 x - 1) + net, loc_y =
y_keep * y + net, so an untrained actor's mean action keeps its genome and its group sign.

Critics: IPPO's sees the same local features as the actor; MAPPO's sees the local features
AND the env's global ``"state"`` [B, S] (broadcast to every robot: an agent-specific global
state). The actor never gets ``"state"``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import MLP, MultiAgentMLP, ProbabilisticActor, TanhNormal

from agents.learned.marl.features import BASE_FEATURES, FeatureSettings
from swarm_ta_env.config import check_choice, check_range

GROUP = "robots"
OBS_KEY = (GROUP, "observation")
CODE_KEY = (GROUP, "code")
FEATURES_KEY = (GROUP, "features")
POLICY_ACTION_KEY = (GROUP, "policy_action")
LOG_PROB_KEY = (GROUP, "policy_action_log_prob")
ACTION_KEY = (GROUP, "action")
VALUE_KEY = (GROUP, "state_value")
STATE_KEY = "state"
ALGOS = ("mappo", "ippo")
ATANH_CLIP = 0.995  # |2x - 1| is clipped here before atanh (x within 0.0025 of the bounds)
Y_KEEP = 1.5  # pre-tanh loc of an untrained actor's y: keeps its sign unless the net overrides


@dataclass(frozen=True)
class NetSettings:
    """Network sizes and initial exploration (saved with a model).

    Attributes:
        hidden: hidden layer widths of actor and critic.
        init_std_x / init_std_y / init_std_rho: initial std of the pre-tanh Gaussian.
        state_dim: length of the global state (MAPPO critic; 0 for IPPO).
        share_params: one actor for every robot (True, parameter sharing) or one parameter set
            per robot (False: TorchRL's ``MultiAgentMLP(share_params=False)``, BenchMARL's
            ``share_policy_params=False``); the critic is shared either way.
        n_agents: robots N, needed (>= 1) when ``share_params`` is False.
    """

    hidden: tuple[int, ...] = (64, 64)
    init_std_x: float = 0.2
    init_std_y: float = 0.7
    init_std_rho: float = 0.5
    state_dim: int = 0
    share_params: bool = True
    n_agents: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        for h in self.hidden:
            check_range("hidden width", h, 1, integer=True)
        for name in ("init_std_x", "init_std_y", "init_std_rho"):
            check_range(name, getattr(self, name), 0, lo_open=True)
        check_range("state_dim", self.state_dim, 0, integer=True)
        check_range("n_agents", self.n_agents, 0, integer=True)
        if not self.share_params and self.n_agents < 1:
            raise ValueError(f"an actor without parameter sharing needs n_agents >= 1, got {self.n_agents}")

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (saved with a model)."""
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d


class ActorNet(nn.Module):
    """features [..., F] -> (loc, scale) [..., A] of the pre-tanh Gaussian; without parameter
    sharing the input must be [..., N, F], robot n's row going through robot n's parameters."""

    def __init__(self, features: FeatureSettings, net: NetSettings) -> None:
        super().__init__()
        self.settings = features
        self.shared = net.share_params
        self.y_index = len(BASE_FEATURES)  # own y, first of the message features
        self.n_actions = 3 if features.messages else 1
        if self.shared:
            self.mlp = MLP(in_features=features.size, out_features=self.n_actions,
                           num_cells=list(net.hidden), activation_class=nn.Tanh)
            last_weight, last_bias = self.mlp[-1].weight, self.mlp[-1].bias
        else:
            self.mlp = MultiAgentMLP(n_agent_inputs=features.size, n_agent_outputs=self.n_actions,
                                     n_agents=net.n_agents, centralized=False, share_params=False,
                                     num_cells=list(net.hidden), activation_class=nn.Tanh)
            last = self.mlp.params[str(2 * len(net.hidden))]  # every robot's output layer
            last_weight, last_bias = last["weight"], last["bias"]
        with torch.no_grad():
            last_bias.zero_()
            last_weight.mul_(0.01)  # residual init: the untrained actor keeps x (and y)
        std = torch.tensor([net.init_std_x, net.init_std_y, net.init_std_rho][: self.n_actions])
        self.log_std = nn.Parameter(std.log())

    def forward(self, feats: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.mlp(feats)
        base = [torch.atanh(feats[..., 0:1].clamp(-ATANH_CLIP, ATANH_CLIP))]  # x2 = 2 x - 1
        if self.n_actions == 3:
            y = feats[..., self.y_index:self.y_index + 1]
            base += [Y_KEEP * y, torch.zeros_like(y)]
        loc = out + torch.cat(base, dim=-1)
        scale = self.log_std.exp().expand_as(loc)
        return loc, scale


class ActionToEnv(nn.Module):
    """The policy's action [..., A] -> the env's normalised action [..., 3] (x, y, rho)."""

    def forward(self, a: torch.Tensor) -> torch.Tensor:
        if a.shape[-1] == 3:
            return a
        ones = torch.ones_like(a)
        return torch.cat([a, ones, torch.zeros_like(a)], dim=-1)


class CriticNet(nn.Module):
    """Local features (+ global state for MAPPO) -> value [..., N, 1].

    The first layer acts on the concatenation [features, state]; it is computed as
    W_f features + W_s state (the same function) so that the state's product is taken once
    per environment instead of once per robot."""

    def __init__(self, features: FeatureSettings, net: NetSettings) -> None:
        super().__init__()
        self.state_dim = net.state_dim
        width = net.hidden[0]
        self.local_in = nn.Linear(features.size, width)
        self.state_in = nn.Linear(net.state_dim, width, bias=False) if net.state_dim else None
        self.mlp = MLP(in_features=width, out_features=1, num_cells=list(net.hidden[1:]),
                       activation_class=nn.Tanh)

    def forward(self, h: torch.Tensor, state: torch.Tensor | None = None) -> torch.Tensor:
        z = self.local_in(h)
        if self.state_in is not None:
            z = z + self.state_in(state).unsqueeze(-2)
        return self.mlp(torch.tanh(z))


def make_actor(features: FeatureSettings, net: NetSettings) -> ProbabilisticActor:
    """The stochastic actor (writes ``policy_action`` and its log-prob)."""
    module = TensorDictModule(ActorNet(features, net), in_keys=[FEATURES_KEY],
                              out_keys=[(GROUP, "loc"), (GROUP, "scale")])
    return ProbabilisticActor(module, in_keys=[(GROUP, "loc"), (GROUP, "scale")],
                              out_keys=[POLICY_ACTION_KEY], distribution_class=TanhNormal,
                              distribution_kwargs={"low": -1.0, "high": 1.0},
                              return_log_prob=True, log_prob_key=LOG_PROB_KEY)


def make_action_writer() -> TensorDictModule:
    """``policy_action`` -> the env's ``action``."""
    return TensorDictModule(ActionToEnv(), in_keys=[POLICY_ACTION_KEY], out_keys=[ACTION_KEY])


def make_critic(algo: str, features: FeatureSettings, net: NetSettings) -> TensorDictModule:
    """MAPPO: local features + global state; IPPO: local features only."""
    check_choice("algo", algo, ALGOS)
    if (algo == "mappo") != (net.state_dim > 0):
        raise ValueError(f"algo {algo!r} needs state_dim {'> 0' if algo == 'mappo' else '= 0'}, "
                         f"got {net.state_dim}")
    keys = [FEATURES_KEY] + ([STATE_KEY] if algo == "mappo" else [])
    return TensorDictModule(CriticNet(features, net), in_keys=keys, out_keys=[VALUE_KEY])
