//! The plugin ABI: the `#[repr(C)]` records and `extern "C"` functions a
//! plugin library exports through one entry symbol.
//!
//! A library exports [`ENTRY_SYMBOL`], an `extern "C" fn() -> *const
//! PluginVTable`. The host reads `abi_version`, `kind` and `layout` (the
//! vtable's head, whose place never changes) before it trusts anything
//! else: a plugin built with other records under the same version number
//! is refused by its layout.
//! Strings and buffers a plugin returns are owned by the plugin and handed
//! back to it to free; slices the host passes are borrowed for the call.
//! The host calls a plugin's functions from several threads at once, so
//! they must be thread-safe, and no thread they start may outlive the call
//! (`plugins/README.md`, "The contract a plugin keeps").

/// The ABI version this crate describes. A plugin built against another is
/// refused. Version 2 added the warp function; version 3 the layout in the
/// vtable's head.
pub const ABI_VERSION: u32 = 3;

/// The symbol every plugin library exports (NUL-terminated for the loader).
pub const ENTRY_SYMBOL: &[u8] = b"deformgen_plugin_entry\0";

/// The entry function's type.
pub type EntryFn = unsafe extern "C" fn() -> *const PluginVTable;

/// What a plugin does, as stored in [`PluginVTable::kind`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PluginKind {
    /// Makes new object states (a state edit or a plan of gripper motions).
    Perturb,
    /// Transfers a demonstration to a new state.
    Warp,
}

impl PluginKind {
    /// The number stored in the vtable.
    pub const fn code(self) -> u32 {
        match self {
            PluginKind::Perturb => 1,
            PluginKind::Warp => 2,
        }
    }

    /// The kind a stored number means, if any.
    pub fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(PluginKind::Perturb),
            2 => Some(PluginKind::Warp),
            _ => None,
        }
    }

    /// Its name in messages and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PluginKind::Perturb => "perturb",
            PluginKind::Warp => "warp",
        }
    }
}

/// A borrowed UTF-8 string.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RawStr {
    /// First byte.
    pub ptr: *const u8,
    /// Length in bytes.
    pub len: usize,
}

impl RawStr {
    /// Borrows `s` (usable in constants).
    pub const fn new(s: &str) -> Self {
        Self {
            ptr: s.as_ptr(),
            len: s.len(),
        }
    }

    /// The string, lossily decoded.
    ///
    /// # Safety
    /// `ptr` must point to `len` readable bytes that outlive the result.
    pub unsafe fn to_string_lossy(&self) -> String {
        if self.ptr.is_null() {
            return String::new();
        }
        // SAFETY: the caller guarantees `len` readable bytes at `ptr`.
        let bytes = unsafe { std::slice::from_raw_parts(self.ptr, self.len) };
        String::from_utf8_lossy(bytes).into_owned()
    }
}

/// A vector allocated by the plugin, handed to the host and back to the plugin to free.
#[repr(C)]
#[derive(Debug)]
pub struct RawVec<T> {
    /// First element (null when empty and never allocated).
    pub ptr: *mut T,
    /// Elements in use.
    pub len: usize,
    /// Elements allocated.
    pub capacity: usize,
}

impl<T> RawVec<T> {
    /// An empty vector that owns nothing.
    pub const fn empty() -> Self {
        Self {
            ptr: std::ptr::null_mut(),
            len: 0,
            capacity: 0,
        }
    }

    /// Gives up `v`'s memory to the foreign side.
    pub fn from_vec(v: Vec<T>) -> Self {
        let mut v = std::mem::ManuallyDrop::new(v);
        Self {
            ptr: v.as_mut_ptr(),
            len: v.len(),
            capacity: v.capacity(),
        }
    }

    /// Takes the memory back, in the library that allocated it.
    ///
    /// # Safety
    /// `self` must come from [`RawVec::from_vec`] in this same library, once.
    pub unsafe fn into_vec(self) -> Vec<T> {
        if self.ptr.is_null() {
            return Vec::new();
        }
        // SAFETY: the caller guarantees the parts came from a Vec<T> of this allocator.
        unsafe { Vec::from_raw_parts(self.ptr, self.len, self.capacity) }
    }

    /// The elements, borrowed.
    ///
    /// # Safety
    /// The vector must be live (not yet freed).
    pub unsafe fn as_slice(&self) -> &[T] {
        if self.ptr.is_null() {
            return &[];
        }
        // SAFETY: the caller guarantees the vector is live.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// How a call ended, as stored in [`CallStatus::code`].
pub mod status {
    /// The call succeeded.
    pub const OK: u32 = 0;
    /// The plugin returned an error; the message says why.
    pub const ERROR: u32 = 1;
    /// The plugin panicked; the message is the panic's.
    pub const PANIC: u32 = 2;
}

/// The result of a call: a [`status`] code and, unless OK, a message owned by the plugin.
#[repr(C)]
#[derive(Debug)]
pub struct CallStatus {
    /// One of [`status`].
    pub code: u32,
    /// UTF-8 message; free it with [`PluginVTable::free_message`].
    pub message: RawVec<u8>,
}

/// One frame of a gripper plan, relative to the previous frame's command:
/// a translation in the world frame, a turn about the tool's own z axis,
/// and the gripper closure to command.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanStep {
    /// Translation of the tool centre point, world frame (metres).
    pub translation: [f32; 3],
    /// Turn about the tool's z axis (radians), applied as R <- R Rz.
    pub yaw: f32,
    /// Gripper closure to command, 0 open to 1 closed.
    pub gripper: f32,
}

/// What a perturbation plugin is given for one state.
#[repr(C)]
#[derive(Debug)]
pub struct PerturbRequest {
    /// The source state's particle positions (host memory, borrowed for the call).
    pub positions: *const [f32; 3],
    /// The object's rest positions, same order and length.
    pub rest: *const [f32; 3],
    /// Number of particles.
    pub particles: usize,
    /// The strategy's parameters as a JSON object.
    pub params: RawStr,
    /// The state's seed.
    pub seed: u64,
    /// The state's index in the run.
    pub index: u64,
    /// Tool centre point at the grasp (metres, base frame).
    pub grasp: [f32; 3],
    /// Height of the table top (metres).
    pub table_height: f32,
}

/// What a perturbation produced, as stored in [`PerturbResponse::kind`].
pub mod response {
    /// The positions buffer holds the edited state.
    pub const EDITED: u32 = 1;
    /// `plan` holds gripper motions for the host to execute.
    pub const PLAN: u32 = 2;
}

/// A perturbation plugin's answer.
#[repr(C)]
#[derive(Debug)]
pub struct PerturbResponse {
    /// One of [`response`].
    pub kind: u32,
    /// The plan, when `kind` is [`response::PLAN`]; free it with [`PluginVTable::free_plan`].
    pub plan: RawVec<PlanStep>,
}

/// A perturbation function: reads `request`, may write the edited positions
/// to `positions_out` (`request.particles` long, holding the source state on
/// entry) and fills `response`.
pub type PerturbFn = unsafe extern "C" fn(
    request: *const PerturbRequest,
    positions_out: *mut [f32; 3],
    response: *mut PerturbResponse,
) -> CallStatus;

/// What a warp plugin is given: the source and target states (same
/// particles, same order), a trajectory of 8-D poses, and its parameters.
#[repr(C)]
#[derive(Debug)]
pub struct WarpRequest {
    /// The state the trajectory was recorded on.
    pub source: *const [f32; 3],
    /// The state to transfer it to.
    pub target: *const [f32; 3],
    /// Number of particles in each.
    pub particles: usize,
    /// The trajectory: per frame [x, y, z, qw, qx, qy, qz, gripper].
    pub trajectory: *const [f32; 8],
    /// Number of frames.
    pub frames: usize,
    /// The method's parameters as a JSON object.
    pub params: RawStr,
}

/// A warp function: reads `request` and writes `request.frames` warped
/// poses to `out` (the trajectory on entry).
pub type WarpFn =
    unsafe extern "C" fn(request: *const WarpRequest, out: *mut [f32; 8]) -> CallStatus;

/// The sizes in bytes of the ABI's records, as the plugin was built: two
/// builds whose layouts differ cannot call each other, whatever their
/// version numbers say.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AbiLayout {
    /// [`PluginVTable`].
    pub vtable: u32,
    /// [`PerturbRequest`].
    pub perturb_request: u32,
    /// [`PerturbResponse`].
    pub perturb_response: u32,
    /// [`WarpRequest`].
    pub warp_request: u32,
    /// [`PlanStep`].
    pub plan_step: u32,
    /// [`CallStatus`].
    pub call_status: u32,
}

impl AbiLayout {
    /// The layout of this crate's records.
    pub const CURRENT: AbiLayout = AbiLayout {
        vtable: size_of::<PluginVTable>() as u32,
        perturb_request: size_of::<PerturbRequest>() as u32,
        perturb_response: size_of::<PerturbResponse>() as u32,
        warp_request: size_of::<WarpRequest>() as u32,
        plan_step: size_of::<PlanStep>() as u32,
        call_status: size_of::<CallStatus>() as u32,
    };
}

impl std::fmt::Display for AbiLayout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "vtable {} B, perturb request {} B, perturb response {} B, warp request {} B, plan step {} B, call status {} B",
            self.vtable,
            self.perturb_request,
            self.perturb_response,
            self.warp_request,
            self.plan_step,
            self.call_status
        )
    }
}

/// The table a plugin exports. Field order is part of the ABI.
#[repr(C)]
#[derive(Debug)]
pub struct PluginVTable {
    /// [`ABI_VERSION`] of the crate the plugin was built with. Always first.
    pub abi_version: u32,
    /// [`PluginKind::code`]. Always second.
    pub kind: u32,
    /// [`AbiLayout::CURRENT`] of the crate the plugin was built with. Always third.
    pub layout: AbiLayout,
    /// The plugin's name (static in the library).
    pub name: RawStr,
    /// The plugin's version (static in the library).
    pub version: RawStr,
    /// The perturbation function, for `perturb` plugins.
    pub perturb: Option<PerturbFn>,
    /// The warp function, for `warp` plugins.
    pub warp: Option<WarpFn>,
    /// Frees a plan the plugin returned.
    pub free_plan: unsafe extern "C" fn(RawVec<PlanStep>),
    /// Frees a message the plugin returned.
    pub free_message: unsafe extern "C" fn(RawVec<u8>),
}

// SAFETY: the vtable holds function pointers and pointers to static strings
// of the library, which are immutable and live as long as the library.
unsafe impl Sync for PluginVTable {}
