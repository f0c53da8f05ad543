"""ctypes mirrors of the payload headers in deformgen-ipc-schemas.

iceoryx2 checks each header's type name, size and alignment when a port
connects; the field offsets are checked against ``deformgen schemas`` by the
project's tests. Change both sides together.
"""

import ctypes
import enum

STATE_DIM = 8
ACTION_DIM = 8
TASK_TEXT_BYTES = 256
MESSAGE_BYTES = 256
CAMERAS = ("front", "wrist")


class PolicyRequestHeader(ctypes.Structure):
    """One observation's header; the payload holds the images (front, wrist;
    none without cameras), then 3 x keypoint_count float32 keypoint positions."""

    _fields_ = [
        ("episode", ctypes.c_uint64),
        ("frame", ctypes.c_uint64),
        ("sim_time", ctypes.c_double),
        ("state", ctypes.c_float * STATE_DIM),
        ("image_width", ctypes.c_uint32),
        ("image_height", ctypes.c_uint32),
        ("camera_count", ctypes.c_uint32),
        ("task_len", ctypes.c_uint32),
        ("task", ctypes.c_uint8 * TASK_TEXT_BYTES),
        ("keypoint_count", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "deformgen::PolicyRequestHeader.v2"


class PolicyResponseHeader(ctypes.Structure):
    """One action chunk's header; the payload holds horizon x action_dim float32."""

    _fields_ = [
        ("status", ctypes.c_uint32),
        ("horizon", ctypes.c_uint32),
        ("action_dim", ctypes.c_uint32),
        ("message_len", ctypes.c_uint32),
        ("message", ctypes.c_uint8 * MESSAGE_BYTES),
    ]

    @staticmethod
    def type_name() -> str:
        return "deformgen::PolicyResponseHeader.v1"


class ParticleFrameHeader(ctypes.Structure):
    """One particle-stream frame's header; the payload holds 3 x particle_count float32."""

    _fields_ = [
        ("job", ctypes.c_uint64),
        ("frame", ctypes.c_uint64),
        ("sim_time", ctypes.c_double),
        ("particle_count", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "deformgen::ParticleFrameHeader.v1"


LABEL_BYTES = 64
PLAN_STEP_FLOATS = 5
FRAME_FLOATS = 8


class PluginRequestHeader(ctypes.Structure):
    """One plugin call's header; the payload (float32) holds the states
    (source and rest, or source and target), for a warp the trajectory,
    then ``params_len`` bytes of JSON parameters packed into whole floats."""

    _fields_ = [
        ("kind", ctypes.c_uint32),
        ("params_len", ctypes.c_uint32),
        ("job", ctypes.c_uint64),
        ("index", ctypes.c_uint64),
        ("seed", ctypes.c_uint64),
        ("particles", ctypes.c_uint64),
        ("frames", ctypes.c_uint64),
        ("grasp", ctypes.c_float * 3),
        ("table_height", ctypes.c_float),
    ]

    @staticmethod
    def type_name() -> str:
        return "deformgen::PluginRequestHeader.v1"


class PluginResponseHeader(ctypes.Structure):
    """One plugin answer's header; the payload (float32) holds the edited
    positions, the plan's steps or the warped trajectory."""

    _fields_ = [
        ("status", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("count", ctypes.c_uint64),
        ("instance", ctypes.c_uint64),
        ("plugin_kind", ctypes.c_uint32),
        ("name_len", ctypes.c_uint32),
        ("version_len", ctypes.c_uint32),
        ("message_len", ctypes.c_uint32),
        ("name", ctypes.c_uint8 * LABEL_BYTES),
        ("version", ctypes.c_uint8 * LABEL_BYTES),
        ("message", ctypes.c_uint8 * MESSAGE_BYTES),
    ]

    @staticmethod
    def type_name() -> str:
        return "deformgen::PluginResponseHeader.v1"


class RequestKind(enum.IntEnum):
    """What a plugin request asks."""

    DESCRIBE = 0
    PERTURB = 1
    WARP = 2
    RETIRE = 3


class ResponseKind(enum.IntEnum):
    """What a plugin response holds."""

    DESCRIPTION = 0
    EDITED = 1
    PLAN = 2
    WARPED = 3
    RETIRED = 4


class ResponseStatus(enum.IntEnum):
    """Whether a plugin call succeeded."""

    OK = 0
    ERROR = 1
    PANIC = 2


class PluginKind(enum.IntEnum):
    """A plugin's kind, as the library ABI numbers it."""

    PERTURB = 1
    WARP = 2


class PolicyStatus(enum.IntEnum):
    """What a response says."""

    ACTIONS = 0
    DONE = 1
    ERROR = 2


def layouts():
    """Every header's layout, in the form ``deformgen schemas`` prints."""
    out = []
    for t in (
        PolicyRequestHeader,
        PolicyResponseHeader,
        ParticleFrameHeader,
        PluginRequestHeader,
        PluginResponseHeader,
    ):
        out.append(
            {
                "type_name": t.type_name(),
                "size": ctypes.sizeof(t),
                "align": ctypes.alignment(t),
                "fields": [
                    {
                        "name": name,
                        "offset": getattr(t, name).offset,
                        "size": getattr(t, name).size,
                    }
                    for name, _ in t._fields_
                ],
            }
        )
    return out


def write_text(array, text: str) -> int:
    """Writes UTF-8 ``text`` into a ctypes byte array, cut to fit; gives the length."""
    data = text.encode("utf-8")[: len(array)]
    while data:
        try:
            data.decode("utf-8")
            break
        except UnicodeDecodeError:
            data = data[:-1]
    ctypes.memset(ctypes.addressof(array), 0, len(array))
    ctypes.memmove(ctypes.addressof(array), data, len(data))
    return len(data)


def read_text(array, length: int) -> str:
    """The UTF-8 text of the first ``length`` bytes of a ctypes byte array."""
    return bytes(array[: min(length, len(array))]).decode("utf-8", errors="replace")
