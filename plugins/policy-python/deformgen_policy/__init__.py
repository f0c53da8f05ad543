"""Serve a robot policy to a deformgen host over iceoryx2 shared memory.

Write ``def act(obs) -> actions`` and hand it to :class:`PolicyServer`::

    from deformgen_policy import PolicyServer

    def act(obs):
        # obs.front, obs.wrist: read-only (H, W, 3) uint8 views of shared memory
        #   (None when the host evaluates with --cameras none)
        # obs.state: read-only (8,) float32 view; obs.task: the instruction
        # obs.environment_state: read-only (3K,) float32 view of the K object
        #   keypoints' positions (x, y, z each, robot base frame)
        return np.tile(obs.state, (10, 1))  # (horizon, 8) float32

    PolicyServer("deformgen/default/policy", act).serve()

Perturbation strategies and warping methods are served the same way, as
processes the host reaches as ``iox2:NAME`` (:class:`PerturbServer`,
:class:`WarpServer`; see ``plugin_server``).
"""

from .payloads import (
    ACTION_DIM,
    STATE_DIM,
    ParticleFrameHeader,
    PolicyRequestHeader,
    PolicyResponseHeader,
    PolicyStatus,
    layouts,
)
from .plugin_server import PerturbServer, Plan, PluginError, WarpServer
from .server import Observation, PolicyServer

__all__ = [
    "ACTION_DIM",
    "STATE_DIM",
    "Observation",
    "PerturbServer",
    "Plan",
    "PluginError",
    "ParticleFrameHeader",
    "PolicyRequestHeader",
    "PolicyResponseHeader",
    "PolicyServer",
    "PolicyStatus",
    "WarpServer",
    "layouts",
]
