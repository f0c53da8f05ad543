"""Perturbation strategies and warping methods as processes.

A deformgen host reaches a plugin process as ``iox2:NAME`` (``--strategy``,
``--method``, ``--warp``, ``plugins load``), over the request-response
service ``deformgen/<run>/plugin/<NAME>``. Each call's states and
trajectory arrive as read-only numpy views of the shared memory the host
wrote them into; nothing is copied. The views are valid only while the
function runs; copy what you keep.

    from deformgen_policy.plugin_server import WarpServer

    def identity(inp):            # inp.source, inp.target: (N, 3) float32
        return inp.trajectory      # (F, 8) float32: x y z qw qx qy qz gripper

    WarpServer("my-warp", identity).serve()

A process that starts under a name takes it over: the process serving it
before is asked to retire, and the host's next job goes to the new one.
"""

import ctypes
import json
import os
import time
from dataclasses import dataclass
from typing import Callable, Optional, Union

import iceoryx2 as iox2
import numpy as np

from .payloads import (
    FRAME_FLOATS,
    PLAN_STEP_FLOATS,
    PluginKind,
    PluginRequestHeader,
    PluginResponseHeader,
    RequestKind,
    ResponseKind,
    ResponseStatus,
    write_text,
)
from .server import IDLE_SLEEP_SECONDS, SPIN_SECONDS, _view

# How long a new server waits for the one it replaces to retire.
RETIRE_WAIT_SECONDS = 5.0


def plugin_service(run: str, name: str) -> str:
    """The service name of plugin ``name`` in host run ``run``."""
    return f"deformgen/{run}/plugin/{name}"


class PluginError(Exception):
    """Raise it to refuse a call: the host records the state as failed with
    the message (any other exception is reported as a crash of the plugin)."""


@dataclass
class PerturbInput:
    """One perturbation call. Arrays are read-only views into shared memory."""

    positions: np.ndarray  # (N, 3) float32, the source state
    rest: np.ndarray  # (N, 3) float32, the object's rest shape
    params: dict  # {"strategy": {...}, "augmentation": {...}}
    seed: int
    index: int
    grasp: np.ndarray  # (3,) float32, tool centre point at the grasp
    table_height: float


@dataclass
class WarpInput:
    """One warp call. Arrays are read-only views into shared memory."""

    source: np.ndarray  # (N, 3) float32
    target: np.ndarray  # (N, 3) float32
    trajectory: np.ndarray  # (F, 8) float32
    params: dict  # {"k", "decay", "rotation", "preset", "method"}


@dataclass
class Plan:
    """A perturbation answered as gripper steps: (S, 5) float32 rows of
    translation x, y, z (metres, world), yaw (radians) and gripper (0-1)."""

    steps: np.ndarray


def _instance() -> int:
    return (time.time_ns() ^ (os.getpid() << 40)) & 0xFFFF_FFFF_FFFF_FFFF


class PluginServer:
    """Serves ``fn`` as plugin ``plugin_name`` ``version`` of ``kind`` under
    ``name`` in host run ``run``. Use :class:`PerturbServer` or
    :class:`WarpServer`."""

    def __init__(self, name, fn, kind, plugin_name=None, version="0.1.0", run="default"):
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.service = plugin_service(run, name)
        self.fn = fn
        self.kind = kind
        self.plugin_name = plugin_name or name
        self.version = version
        self.instance = _instance()
        self.node = (
            iox2.NodeBuilder.new()
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        self.port_factory = (
            self.node.service_builder(iox2.ServiceName.new(self.service))
            .request_response(iox2.Slice[ctypes.c_float], iox2.Slice[ctypes.c_float])
            .request_header(PluginRequestHeader)
            .response_header(PluginResponseHeader)
            .open_or_create()
        )
        self.server = (
            self.port_factory.server_builder()
            .initial_max_slice_len(1024)
            .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
            .create()
        )
        self.client = self.port_factory.client_builder().create()
        self.answered = 0
        self.retired = False
        self._retiring = None
        if self.port_factory.dynamic_config.number_of_servers > 1:
            request = self.client.loan_slice_uninit(0)
            header = request.user_header().contents
            header.kind = int(RequestKind.RETIRE)
            header.job = self.instance
            self._retiring = (request.assume_init().send(), time.monotonic())

    def ready(self) -> bool:
        """Whether this server is the one serving (the one it replaced has retired)."""
        if self._retiring is not None:
            pending, since = self._retiring
            # Retired: it answered, or it left before its answer was read.
            left = not pending.is_connected
            if pending.receive() is not None or left or time.monotonic() - since > RETIRE_WAIT_SECONDS:
                self._retiring = None
        return self._retiring is None

    def serve_once(self) -> bool:
        """Answers one waiting request; gives whether there was one."""
        self.ready()
        request = self.server.receive()
        if request is None:
            return False
        header = request.user_header().contents
        try:
            kind = header.kind
            if kind == RequestKind.RETIRE:
                if header.job != self.instance:
                    self._respond(request, ResponseStatus.OK, ResponseKind.RETIRED, None, "")
                    self.retired = True
                return True
            if kind == RequestKind.DESCRIBE:
                self._respond(request, ResponseStatus.OK, ResponseKind.DESCRIPTION, None, "")
                return True
            try:
                answer_kind, values = self._call(header, request.payload().data_ptr)
                self._respond(request, ResponseStatus.OK, answer_kind, values, "")
            except PluginError as e:
                self._respond(request, ResponseStatus.ERROR, ResponseKind.DESCRIPTION, None, str(e))
            except Exception as e:  # the host fails the state with this message
                message = f"{type(e).__name__}: {e}"
                self._respond(request, ResponseStatus.PANIC, ResponseKind.DESCRIPTION, None, message)
            self.answered += 1
            return True
        finally:
            request.delete()

    def serve(self, calls: Optional[int] = None, on_ready: Optional[Callable[[], None]] = None) -> str:
        """Serves until ``calls`` calls are answered (forever when None) or a
        newer process takes the name; ``on_ready`` is called once this server
        serves. Gives ``"retired"`` or ``"done"``."""
        last = time.monotonic()
        while calls is None or self.answered < calls:
            if on_ready is not None and self.ready():
                on_ready()
                on_ready = None
            if self.serve_once():
                last = time.monotonic()
                if self.retired:
                    return "retired"
            elif time.monotonic() - last > SPIN_SECONDS:
                time.sleep(IDLE_SLEEP_SECONDS)
        return "done"

    def _call(self, header, address):
        raise NotImplementedError

    def _params(self, header, address, data_floats):
        raw = ctypes.string_at(address + 4 * data_floats, header.params_len)
        return json.loads(raw.decode("utf-8")) if raw.strip() else {}

    def _respond(self, request, status, kind, values, message):
        flat = None if values is None else np.ascontiguousarray(values, dtype=np.float32).reshape(-1)
        floats = 0 if flat is None else flat.size
        per_entry = {ResponseKind.EDITED: 3, ResponseKind.PLAN: PLAN_STEP_FLOATS, ResponseKind.WARPED: FRAME_FLOATS}.get(kind, 1)
        response = request.loan_slice_uninit(floats)
        header = response.user_header().contents
        header.status = int(status)
        header.kind = int(kind)
        header.count = floats // per_entry
        header.instance = self.instance
        header.plugin_kind = int(self.kind)
        header.name_len = write_text(header.name, self.plugin_name)
        header.version_len = write_text(header.version, self.version)
        header.message_len = write_text(header.message, message)
        if floats:
            ctypes.memmove(response.payload().data_ptr, flat.ctypes.data, flat.nbytes)
        response.assume_init().send()


def _states(header, address, count):
    n = header.particles
    return [
        _view(address + 12 * n * k, 3 * n, ctypes.c_float, np.float32, (n, 3)) for k in range(count)
    ]


class PerturbServer(PluginServer):
    """Serves ``fn(PerturbInput)``, which returns the edited positions as an
    (N, 3) array, or a :class:`Plan` of gripper steps for the host to execute."""

    def __init__(self, name, fn: Callable[[PerturbInput], Union[np.ndarray, Plan]], **kwargs):
        super().__init__(name, fn, PluginKind.PERTURB, **kwargs)

    def _call(self, header, address):
        if header.kind != RequestKind.PERTURB:
            raise PluginError(f"this is a perturbation plugin; it was asked a request of kind {header.kind}")
        n = header.particles
        positions, rest = _states(header, address, 2)
        grasp_address = ctypes.addressof(header) + PluginRequestHeader.grasp.offset
        inp = PerturbInput(
            positions=positions,
            rest=rest,
            params=self._params(header, address, 6 * n),
            seed=header.seed,
            index=header.index,
            grasp=_view(grasp_address, 3, ctypes.c_float, np.float32, (3,)),
            table_height=header.table_height,
        )
        out = self.fn(inp)
        if isinstance(out, Plan):
            steps = np.asarray(out.steps, dtype=np.float32)
            if steps.ndim != 2 or steps.shape[1] != PLAN_STEP_FLOATS:
                raise PluginError(f"the plan has shape {steps.shape}; give (steps, 5)")
            return ResponseKind.PLAN, steps
        edited = np.asarray(out, dtype=np.float32)
        if edited.shape != (n, 3):
            raise PluginError(f"the edited state has shape {edited.shape}; give ({n}, 3)")
        return ResponseKind.EDITED, edited


class WarpServer(PluginServer):
    """Serves ``fn(WarpInput)``, which returns the warped trajectory as an (F, 8) array."""

    def __init__(self, name, fn: Callable[[WarpInput], np.ndarray], **kwargs):
        super().__init__(name, fn, PluginKind.WARP, **kwargs)

    def _call(self, header, address):
        if header.kind != RequestKind.WARP:
            raise PluginError(f"this is a warp plugin; it was asked a request of kind {header.kind}")
        n, frames = header.particles, header.frames
        source, target = _states(header, address, 2)
        trajectory = _view(address + 24 * n, FRAME_FLOATS * frames, ctypes.c_float, np.float32, (frames, FRAME_FLOATS))
        inp = WarpInput(
            source=source,
            target=target,
            trajectory=trajectory,
            params=self._params(header, address, 6 * n + FRAME_FLOATS * frames),
        )
        warped = np.asarray(self.fn(inp), dtype=np.float32)
        if warped.shape != (frames, FRAME_FLOATS):
            raise PluginError(f"the warped trajectory has shape {warped.shape}; give ({frames}, 8)")
        return ResponseKind.WARPED, warped
