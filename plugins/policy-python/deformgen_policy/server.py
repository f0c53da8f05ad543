"""The policy side of ``deformgen/<run>/policy``.

Each request's images and object keypoints are handed to ``act`` as
read-only numpy views of the shared memory the host wrote them into:
nothing is copied. The views are valid only while ``act`` runs; copy what
you keep.
"""

import ctypes
import time
from dataclasses import dataclass
from typing import Callable, Optional

import iceoryx2 as iox2
import numpy as np

from .payloads import (
    ACTION_DIM,
    PolicyRequestHeader,
    PolicyResponseHeader,
    PolicyStatus,
    read_text,
    write_text,
)

# How long the server spins after a request before it sleeps between polls.
SPIN_SECONDS = 0.005
IDLE_SLEEP_SECONDS = 0.0002


@dataclass
class Observation:
    """One observation. Arrays are read-only views into shared memory.

    ``environment_state`` holds the object keypoints' positions, x, y, z of
    each in the robot base frame (3 x K float32); ``front`` and ``wrist`` are
    None when the host evaluates without cameras.
    """

    episode: int
    frame: int
    sim_time: float
    task: str
    state: np.ndarray
    front: Optional[np.ndarray]
    wrist: Optional[np.ndarray]
    environment_state: np.ndarray


def _view(address: int, count: int, ctype, dtype, shape):
    buffer = (ctype * count).from_address(address)
    array = np.frombuffer(buffer, dtype=dtype, count=count).reshape(shape)
    array.flags.writeable = False
    return array


def observation(header: PolicyRequestHeader, payload_address: int) -> Observation:
    """The observation of a request, as views over its header and payload."""
    h, w = header.image_height, header.image_width
    image_bytes = h * w * 3
    cameras = header.camera_count > 0
    # The 0.10 Python binding's Slice length counts bytes, not elements, so
    # the sizes come from the header (formats.md).
    state_address = ctypes.addressof(header) + PolicyRequestHeader.state.offset

    def image(k):
        address = payload_address + k * image_bytes
        return _view(address, image_bytes, ctypes.c_uint8, np.uint8, (h, w, 3))

    keypoints = 3 * header.keypoint_count
    environment_address = payload_address + header.camera_count * image_bytes
    return Observation(
        episode=header.episode,
        frame=header.frame,
        sim_time=header.sim_time,
        task=read_text(header.task, header.task_len),
        state=_view(state_address, 8, ctypes.c_float, np.float32, (8,)),
        front=image(0) if cameras else None,
        wrist=image(1) if cameras else None,
        environment_state=_view(environment_address, keypoints, ctypes.c_float, np.float32, (keypoints,)),
    )


class PolicyServer:
    """Answers a deformgen host's observations with ``act(obs)``.

    ``act`` returns an (horizon, 8) array of actions (x, y, z, qw, qx, qy,
    qz, gripper), or ``None`` to end the episode. An exception is sent to
    the host as an error, which fails that episode, and serving goes on.
    """

    def __init__(
        self,
        service: str,
        act: Callable[[Observation], Optional[np.ndarray]],
        max_horizon: int = 64,
    ):
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.service = service
        self.act = act
        self.node = (
            iox2.NodeBuilder.new()
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        self.port_factory = (
            self.node.service_builder(iox2.ServiceName.new(service))
            .request_response(iox2.Slice[ctypes.c_uint8], iox2.Slice[ctypes.c_float])
            .request_header(PolicyRequestHeader)
            .response_header(PolicyResponseHeader)
            .open_or_create()
        )
        self.server = (
            self.port_factory.server_builder()
            .initial_max_slice_len(max_horizon * ACTION_DIM)
            .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
            .create()
        )
        self.answered = 0

    def serve_once(self) -> bool:
        """Answers one waiting request; gives whether there was one."""
        request = self.server.receive()
        if request is None:
            return False
        header = request.user_header().contents
        obs = observation(header, request.payload().data_ptr)
        try:
            actions = self.act(obs)
            if actions is None:
                self._respond(request, PolicyStatus.DONE, None, "")
            else:
                chunk = np.ascontiguousarray(actions, dtype=np.float32)
                if chunk.ndim != 2:
                    raise ValueError(f"act returned shape {chunk.shape}; return (horizon, 8)")
                self._respond(request, PolicyStatus.ACTIONS, chunk, "")
        except Exception as e:  # the host fails the episode with this message
            self._respond(request, PolicyStatus.ERROR, None, f"{type(e).__name__}: {e}")
        finally:
            del obs
            request.delete()
        self.answered += 1
        return True

    def _respond(self, request, status, chunk, message):
        horizon, dim = (0, ACTION_DIM) if chunk is None else chunk.shape
        response = request.loan_slice_uninit(horizon * dim)
        header = response.user_header().contents
        header.status = int(status)
        header.horizon = horizon
        header.action_dim = dim
        header.message_len = write_text(header.message, message)
        if chunk is not None and chunk.size:
            ctypes.memmove(response.payload().data_ptr, chunk.ctypes.data, chunk.nbytes)
        response.assume_init().send()

    def serve(self, requests: Optional[int] = None):
        """Serves until ``requests`` have been answered (forever when None)."""
        last = time.monotonic()
        while requests is None or self.answered < requests:
            if self.serve_once():
                last = time.monotonic()
            elif time.monotonic() - last > SPIN_SECONDS:
                time.sleep(IDLE_SLEEP_SECONDS)
