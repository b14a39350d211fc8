//! The exported C types and functions: the only module of the crate that
//! may use `unsafe` (raw pointers from C). Every `unsafe` block states why
//! it is sound.
//!
//! Soundness rests on three rules the header states for the caller, and on
//! checks this module makes itself:
//!
//! 1. A non-null `ShoalFish *` points to a whole, 8-aligned [`ShoalFish`]
//!    whose bytes are initialised (C static storage, `= {0}`, `memset`, or a
//!    previous [`shoal_fish_init`]). The library checks the magic word that
//!    init stores, so storage that was never initialised is refused, not
//!    read as a controller.
//! 2. Non-null buffers (`rx`, `tx`, `neighbours`, the config and status
//!    structs) are valid for their stated length. The library checks that
//!    `rx`, `tx` and the fish do not overlap (Rust's aliasing rules forbid a
//!    `&mut` to memory that is also read through another reference).
//! 3. No two calls on the same fish run at the same time (the library has
//!    no locks: an interrupt handler must not call into a fish the main loop
//!    is ticking).
#![allow(unsafe_code)]

use core::mem::{align_of, needs_drop, size_of};
use core::ptr;

use shoal_fish::{
    Estimator, FishConfig, FishController, FishError, LinkStats, OUTBOX, SafeAction, SpeedTable,
    Status,
};
use shoal_link::{AckResult, DecoderStats, MAX_WIRE};

/// Size of a `ShoalFish` in 64-bit words. Enough for the controller on
/// every target (the largest layout is a 64-bit host's; a 32-bit target
/// leaves some words unused); checked at compile time.
pub const SHOAL_FISH_WORDS: usize = 242;
/// Capacity of the speed table (rows); the library uses the thesis's table.
pub const SHOAL_FISH_ROWS: usize = 16;
/// Most formation neighbours of `shoal_fish_set_coupling`.
pub const SHOAL_FISH_NEIGHBOURS: usize = 6;
/// The longest link frame on the wire (bytes): a transmit buffer of this
/// size always takes at least one frame per tick.
pub const SHOAL_FISH_MAX_WIRE: usize = 29;
/// Transmit buffer that takes every queued frame in one tick (bytes): the
/// outgoing queue's 16 packets of `SHOAL_FISH_MAX_WIRE` bytes.
pub const SHOAL_FISH_TX_BYTES: usize = 464;

/// "SHOALFIS": marks storage that holds an initialised fish.
const MAGIC: u64 = 0x5348_4f41_4c46_4953;

/// The controller behind the ABI.
type Controller = FishController<f32, SHOAL_FISH_ROWS, SHOAL_FISH_NEIGHBOURS>;

/// What the storage of a [`ShoalFish`] holds once initialised: the magic
/// word, then the controller.
#[repr(C)]
struct Slot {
    magic: u64,
    fish: Controller,
}

// The storage fits the controller and is aligned for it on this target;
// the controller needs no destructor (so storage can be overwritten or
// abandoned without leaking anything); the constants of the header agree
// with the crates' values.
const _: () = {
    assert!(size_of::<Controller>() + 8 <= 8 * SHOAL_FISH_WORDS);
    assert!(size_of::<Slot>() <= size_of::<ShoalFish>());
    assert!(align_of::<Slot>() <= align_of::<ShoalFish>());
    assert!(align_of::<Controller>() <= 8);
    assert!(!needs_drop::<Controller>());
    assert!(SHOAL_FISH_MAX_WIRE == MAX_WIRE);
    assert!(SHOAL_FISH_TX_BYTES == OUTBOX * MAX_WIRE);
};

/// Storage for one fish, allocated by the caller (e.g. `static ShoalFish
/// fish;`) and initialised by `shoal_fish_init`. Opaque: only the library
/// reads or writes its words. It holds no pointer into itself, so it may be
/// copied (the copy is an independent fish in the same state).
#[repr(C)]
pub struct ShoalFish {
    _opaque: [u64; SHOAL_FISH_WORDS],
}

/// Return codes: 0 for success, a negative value naming what was refused
/// (one per configuration field, one per other cause).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShoalFishStatus {
    /// Success.
    Ok = 0,
    /// A required pointer was null.
    ErrNull = -1,
    /// The `ShoalFish` was never initialised by `shoal_fish_init`.
    ErrUninit = -2,
    /// An argument is outside its enumeration (safe kind, estimator), or the
    /// buffers of a tick overlap each other or the fish.
    ErrArgument = -3,
    /// A gait command was refused by the transition layer (frequency
    /// outside the speed table or direction offset too large); the gait in
    /// force is unchanged.
    ErrRejected = -4,
    /// More than `SHOAL_FISH_NEIGHBOURS` neighbours.
    ErrTooManyNeighbours = -5,
    /// The CPG or the transition layer refused a value (at init: the safe
    /// gait is outside the speed table).
    ErrCpg = -6,
    /// The formation law refused a value (gamma must be finite and > 0).
    ErrFormation = -7,
    /// A configuration field not listed below (a newer controller).
    ErrConfig = -10,
    /// `id` is 255 (the broadcast address).
    ErrId = -11,
    /// `host` equals `id` or is 255.
    ErrHost = -12,
    /// `control_period_us` is outside 100..=1000000.
    ErrControlPeriod = -13,
    /// `feedback_period_us` is neither 0 nor at least the control period.
    ErrFeedbackPeriod = -14,
    /// `phase_period_us` is neither 0 nor at least the control period.
    ErrPhasePeriod = -15,
    /// `phase_offset_us` is not below `phase_period_us`.
    ErrPhaseOffset = -16,
    /// `phase_bits` is outside 1..=16.
    ErrPhaseBits = -17,
    /// `heartbeat_ms` is 0.
    ErrHeartbeat = -18,
    /// `link_timeout_ms` does not exceed `heartbeat_ms`.
    ErrLinkTimeout = -19,
    /// The battery voltage is outside [0, 12.75] V or not finite.
    ErrBattery = -20,
    /// The safe gait is not finite, or `safe_kind` is not a
    /// `ShoalFishSafeKind`.
    ErrSafe = -21,
    /// A neighbour address equals the fish's own or 255.
    ErrNeighbours = -22,
    /// A heading reading or a heading-hold value is refused: a non-finite
    /// reading or target, a gain outside (0, 50], or a limit outside
    /// (0, 1] rad.
    ErrHeading = -23,
}

/// The fish's mode, as in the link's HEARTBEAT and FEEDBACK.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShoalFishMode {
    /// Powered, not swimming (after init, reset or STOP).
    Idle = 0,
    /// Swimming under the host's (or the board's) commands.
    Swim = 1,
    /// Host lost: the safe action is in force.
    Safe = 2,
}

/// What the fish does when its host falls silent (`ShoalFishConfig::safe_kind`).
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShoalFishSafeKind {
    /// Stop undulating (amplitudes decay to 0; the fish glides to a halt).
    Stop = 0,
    /// Hold the gait `safe_nu`, `safe_x` (must be inside the speed table).
    Gait = 1,
}

/// How neighbours' PHASE frames become phase estimates
/// (`shoal_fish_set_coupling`'s `estimator`).
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShoalFishEstimator {
    /// The received phase as it is (zero-order hold); `latency_us` ignored.
    Hold = 0,
    /// Dead reckoning at the frame's frequency from its sampling time, the
    /// arrival time minus `latency_us`.
    DeadReckon = 1,
}

/// The configuration of one fish: the C mirror of `shoal_fish::FishConfig`.
/// Fill it with `shoal_fish_config_default` and change fields.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShoalFishConfig {
    /// The fish's link address, 0..=254.
    pub id: u8,
    /// The host's address (commands are accepted from it only); differs
    /// from `id` and from 255.
    pub host: u8,
    /// This boot's session epoch (from a random source or a boot counter).
    pub epoch: u8,
    /// Bits of a turn the broadcast phase is quantized to, 1..=16.
    pub phase_bits: u8,
    /// The safe action: a `ShoalFishSafeKind` value.
    pub safe_kind: u8,
    /// Control period (µs), 100..=1000000: one CPG step per period.
    pub control_period_us: u32,
    /// FEEDBACK period to the host (µs), 0 for none, else at least the
    /// control period.
    pub feedback_period_us: u32,
    /// PHASE broadcast period (µs), 0 for none, else at least the control
    /// period.
    pub phase_period_us: u32,
    /// Offset of the first PHASE broadcast (µs), below the period: the
    /// fish's slot on a shared radio.
    pub phase_offset_us: u32,
    /// Heartbeat period (ms), > 0.
    pub heartbeat_ms: u32,
    /// Host silence after which the safe action starts (ms), above
    /// `heartbeat_ms`.
    pub link_timeout_ms: u32,
    /// Safe gait frequency nu (Hz), for `SHOAL_FISH_SAFE_KIND_GAIT`.
    pub safe_nu: f32,
    /// Safe gait direction offset X (rad, > 0 turns right), for
    /// `SHOAL_FISH_SAFE_KIND_GAIT`.
    pub safe_x: f32,
    /// Battery voltage reported in heartbeats (V), 0..=12.75.
    pub battery_v: f32,
}

/// What one control tick produces.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShoalFishTick {
    /// Joint angles theta_1..3 (rad) for the servos (0 when `status` is an
    /// error).
    pub angles: [f32; 3],
    /// Bytes written to `tx`: whole frames to send.
    pub tx_len: usize,
    /// `SHOAL_FISH_STATUS_OK`, or why nothing was done (null or
    /// uninitialised fish, overlapping buffers).
    pub status: i32,
}

/// The fish's link counters (all wrapping at 2^32).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShoalFishLinkStats {
    /// Frames accepted from the host.
    pub host_frames: u32,
    /// Duplicate host frames dropped.
    pub duplicates: u32,
    /// Host sequence numbers skipped (frames lost), net of late ones.
    pub gaps: u32,
    /// Host frames that arrived out of order within the window.
    pub late: u32,
    /// Host restarts recognised (new epoch, or a counter far behind).
    pub host_restarts: u32,
    /// Stale commands dropped (older than the last applied).
    pub stale_commands: u32,
    /// Commands applied (accepted or rejected), each acknowledged.
    pub commands: u32,
    /// Frames from sources that are neither host nor neighbour, or
    /// commands from a source other than the host.
    pub ignored: u32,
    /// PHASE frames accepted from neighbours.
    pub phases: u32,
    /// Times the host was lost (safe state entered).
    pub link_losses: u32,
    /// Packets queued for transmission.
    pub tx_packets: u32,
    /// Packets dropped because the outgoing queue was full.
    pub tx_dropped: u32,
}

/// The link decoder's counters (all wrapping at 2^32).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShoalFishDecoderStats {
    /// Bytes fed.
    pub bytes: u32,
    /// Frames accepted.
    pub frames: u32,
    /// Frames dropped: invalid COBS.
    pub cobs: u32,
    /// Frames dropped: no delimiter within the longest frame.
    pub too_long: u32,
    /// Frames dropped: shorter than header and CRC.
    pub too_short: u32,
    /// Frames dropped: unknown protocol version.
    pub bad_version: u32,
    /// Frames dropped: unknown message id.
    pub unknown_message: u32,
    /// Frames dropped: wrong payload length for the message id.
    pub bad_length: u32,
    /// Frames dropped: CRC mismatch.
    pub crc: u32,
    /// Frames dropped: an undefined enumeration value or a broadcast source.
    pub bad_payload: u32,
}

/// A snapshot of one fish (`shoal_fish_status`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShoalFishStatusOut {
    /// 1 if the fish is initialised and the other fields are filled, 0 if
    /// not (then every field is 0).
    pub valid: u8,
    /// Mode: a `ShoalFishMode` value.
    pub mode: u8,
    /// 1 while the host is heard (within the link time-out), else 0.
    pub host_link_up: u8,
    /// 1 once any frame from the host has arrived, else 0.
    pub host_heard: u8,
    /// Neighbours whose phase entered the last coupling term.
    pub neighbours_heard: u8,
    /// Control ticks that were too late to catch up (the step clock skipped
    /// ahead).
    pub overruns: u32,
    /// Time of the last CPG step (µs).
    pub t_us: u64,
    /// The fish's time of the last frame from the host (µs); valid only
    /// when `host_heard` is 1.
    pub host_last_heard_us: u64,
    /// Commanded frequency nu in force (Hz).
    pub cmd_nu: f32,
    /// Commanded direction offset X in force (rad).
    pub cmd_x: f32,
    /// Measured frequency of joint 1 (Hz).
    pub nu: f32,
    /// Phase of joint 1 (rad, wrapped to [0, 2 pi)).
    pub phase: f32,
    /// Joint angles theta_1..3 (rad).
    pub theta: [f32; 3],
    /// Amplitude states r_1..3 (rad).
    pub r: [f32; 3],
    /// The formation coupling's last correction of joint 1's phase velocity
    /// (rad/s; 0 without coupling).
    pub coupling: f32,
    /// Packets waiting for room in a transmit buffer.
    pub queued: u32,
    /// 1 while the heading hold is set (it steers only in swim mode).
    pub heading_hold: u8,
    /// The last heading reading (rad, in [-pi, pi)).
    pub heading: f32,
    /// The hold's target heading (rad, in [-pi, pi); 0 without a hold).
    pub heading_target: f32,
    /// The heading error target - heading, wrapped to [-pi, pi) (rad; 0
    /// without a hold).
    pub heading_error: f32,
    /// The offset the hold steered with in the last tick (rad; 0 when it
    /// did not steer).
    pub steer_x: f32,
    /// Link counters.
    pub link: ShoalFishLinkStats,
    /// Decoder counters.
    pub decoder: ShoalFishDecoderStats,
}

/// The code of a refused configuration or setter value.
fn code(e: &FishError) -> ShoalFishStatus {
    use ShoalFishStatus as S;
    match e {
        FishError::Config { field, .. } => match *field {
            "id" => S::ErrId,
            "host" => S::ErrHost,
            "control_period_us" => S::ErrControlPeriod,
            "feedback_period_us" => S::ErrFeedbackPeriod,
            "phase_period_us" => S::ErrPhasePeriod,
            "phase_offset_us" => S::ErrPhaseOffset,
            "phase_bits" => S::ErrPhaseBits,
            "heartbeat_ms" => S::ErrHeartbeat,
            "link_timeout_ms" => S::ErrLinkTimeout,
            "battery_v" => S::ErrBattery,
            "safe" => S::ErrSafe,
            "neighbours" => S::ErrNeighbours,
            "lags" => S::ErrArgument,
            "heading" | "heading.target" | "heading.gain" | "heading.limit" => S::ErrHeading,
            _ => S::ErrConfig,
        },
        FishError::TooManyNeighbours { .. } => S::ErrTooManyNeighbours,
        FishError::Cpg(_) => S::ErrCpg,
        FishError::Formation(_) => S::ErrFormation,
        _ => S::ErrConfig,
    }
}

fn status_of(r: Result<(), FishError>) -> i32 {
    match r {
        Ok(()) => ShoalFishStatus::Ok as i32,
        Err(e) => code(&e) as i32,
    }
}

fn ack_status(r: AckResult) -> i32 {
    match r {
        AckResult::Accepted => ShoalFishStatus::Ok as i32,
        _ => ShoalFishStatus::ErrRejected as i32,
    }
}

/// The Rust configuration of a C one (a struct literal, so that a field
/// added to `FishConfig` fails to compile here until the mirror has it).
fn to_config(c: &ShoalFishConfig) -> Result<FishConfig<f32>, ShoalFishStatus> {
    let safe = match c.safe_kind {
        k if k == ShoalFishSafeKind::Stop as u8 => SafeAction::Stop,
        k if k == ShoalFishSafeKind::Gait as u8 => SafeAction::Gait {
            nu: c.safe_nu,
            x: c.safe_x,
        },
        _ => return Err(ShoalFishStatus::ErrSafe),
    };
    Ok(FishConfig {
        id: c.id,
        host: c.host,
        epoch: c.epoch,
        control_period_us: c.control_period_us,
        feedback_period_us: c.feedback_period_us,
        phase_period_us: c.phase_period_us,
        phase_offset_us: c.phase_offset_us,
        phase_bits: c.phase_bits,
        heartbeat_ms: c.heartbeat_ms,
        link_timeout_ms: c.link_timeout_ms,
        safe,
        battery_v: c.battery_v,
    })
}

/// The C configuration of a Rust one.
fn from_config(c: &FishConfig<f32>) -> ShoalFishConfig {
    let FishConfig {
        id,
        host,
        epoch,
        control_period_us,
        feedback_period_us,
        phase_period_us,
        phase_offset_us,
        phase_bits,
        heartbeat_ms,
        link_timeout_ms,
        safe,
        battery_v,
    } = *c;
    let (safe_kind, safe_nu, safe_x) = match safe {
        SafeAction::Stop => (ShoalFishSafeKind::Stop, 0.0, 0.0),
        SafeAction::Gait { nu, x } => (ShoalFishSafeKind::Gait, nu, x),
    };
    ShoalFishConfig {
        id,
        host,
        epoch,
        phase_bits,
        safe_kind: safe_kind as u8,
        control_period_us,
        feedback_period_us,
        phase_period_us,
        phase_offset_us,
        heartbeat_ms,
        link_timeout_ms,
        safe_nu,
        safe_x,
        battery_v,
    }
}

fn link_stats(s: &LinkStats) -> ShoalFishLinkStats {
    let LinkStats {
        host_frames,
        duplicates,
        gaps,
        late,
        host_restarts,
        stale_commands,
        commands,
        ignored,
        phases,
        link_losses,
        tx_packets,
        tx_dropped,
    } = *s;
    ShoalFishLinkStats {
        host_frames,
        duplicates,
        gaps,
        late,
        host_restarts,
        stale_commands,
        commands,
        ignored,
        phases,
        link_losses,
        tx_packets,
        tx_dropped,
    }
}

fn decoder_stats(s: &DecoderStats) -> ShoalFishDecoderStats {
    let DecoderStats {
        bytes,
        frames,
        cobs,
        too_long,
        too_short,
        bad_version,
        unknown_message,
        bad_length,
        crc,
        bad_payload,
    } = *s;
    ShoalFishDecoderStats {
        bytes,
        frames,
        cobs,
        too_long,
        too_short,
        bad_version,
        unknown_message,
        bad_length,
        crc,
        bad_payload,
    }
}

fn status_out(fish: &Controller) -> ShoalFishStatusOut {
    let Status {
        t_us,
        mode,
        cmd_nu,
        cmd_x,
        nu,
        phase,
        theta,
        r,
        host_link_up,
        host_last_heard_us,
        coupling,
        neighbours_heard,
        overruns,
        heading_hold,
        heading,
        heading_target,
        heading_error,
        steer_x,
        link,
        decoder,
    } = fish.status();
    ShoalFishStatusOut {
        valid: 1,
        mode: mode as u8,
        host_link_up: u8::from(host_link_up),
        neighbours_heard,
        overruns,
        t_us,
        host_last_heard_us: host_last_heard_us.unwrap_or(0),
        host_heard: u8::from(host_last_heard_us.is_some()),
        cmd_nu,
        cmd_x,
        nu,
        phase,
        theta,
        r,
        coupling,
        queued: u32::try_from(fish.queued_packets()).unwrap_or(u32::MAX),
        heading_hold: u8::from(heading_hold),
        heading,
        heading_target,
        heading_error,
        steer_x,
        link: link_stats(&link),
        decoder: decoder_stats(&decoder),
    }
}

/// Whether the byte ranges [a, a + a_len) and [b, b + b_len) share a byte.
fn overlaps(a: usize, a_len: usize, b: usize, b_len: usize) -> bool {
    a_len != 0 && b_len != 0 && a < b.saturating_add(b_len) && b < a.saturating_add(a_len)
}

/// The controller in `fish`, for reading.
///
/// # Safety
///
/// `fish` is null or points to a [`ShoalFish`] whose bytes are initialised
/// (rule 1 of the module documentation) and that no one writes during the
/// returned borrow (rule 3).
unsafe fn controller<'a>(fish: *const ShoalFish) -> Result<&'a Controller, ShoalFishStatus> {
    if fish.is_null() {
        return Err(ShoalFishStatus::ErrNull);
    }
    let slot = fish.cast::<Slot>();
    // SAFETY: `fish` is non-null and points to a whole `ShoalFish` (caller's
    // contract), which is 8-aligned and at least `size_of::<Slot>()` bytes
    // (compile-time asserts), so `magic`, the first `u64` of `Slot` at
    // offset 0, is in bounds and aligned; its bytes are initialised (rule
    // 1), and any `u64` bit pattern is valid. No reference is made before
    // the check.
    let magic = unsafe { ptr::addr_of!((*slot).magic).read() };
    if magic != MAGIC {
        return Err(ShoalFishStatus::ErrUninit);
    }
    // SAFETY: the magic word is written only by `shoal_fish_init`, in the
    // same `ptr::write` as a valid `Controller` at `slot.fish` (in bounds
    // and aligned, as above), and no function of this library writes the
    // storage otherwise except through a `&mut Controller`, which keeps it
    // valid; so `slot.fish` holds a valid controller. The caller guarantees
    // that nothing writes the storage while the borrow lives (rule 3).
    Ok(unsafe { &(*slot).fish })
}

/// The controller in `fish`, for writing.
///
/// # Safety
///
/// As [`controller`], and no other reference to the storage exists during
/// the returned borrow (rule 3).
unsafe fn controller_mut<'a>(fish: *mut ShoalFish) -> Result<&'a mut Controller, ShoalFishStatus> {
    // SAFETY: the same contract as ours, minus exclusivity.
    unsafe { controller(fish) }?;
    let slot = fish.cast::<Slot>();
    // SAFETY: `controller` checked that `fish` is non-null and holds an
    // initialised fish (valid `Controller` at `slot.fish`, in bounds and
    // aligned). The reference returned by `controller` is dropped, and the
    // caller guarantees no other access to the storage while this one
    // lives, so the `&mut` is unique.
    Ok(unsafe { &mut (*slot).fish })
}

/// Fills `out` with the default configuration of fish `id`: host 0 (1 for
/// fish 0), epoch 0, 50 Hz control, 10 Hz FEEDBACK, 4 Hz PHASE at 16 bits
/// in slot 0, 1 s heartbeats, the safe action (stop) after 4.5 s of host
/// silence, 5 V battery. Returns `SHOAL_FISH_STATUS_OK`, or
/// `SHOAL_FISH_STATUS_ERR_NULL` if `out` is null.
///
/// # Safety
///
/// `out` is null or points to writable memory for one `ShoalFishConfig`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_config_default(id: u8, out: *mut ShoalFishConfig) -> i32 {
    if out.is_null() {
        return ShoalFishStatus::ErrNull as i32;
    }
    let c = from_config(&FishConfig::<f32>::new(id));
    // SAFETY: `out` is non-null and valid for writing one aligned
    // `ShoalFishConfig` (caller's contract); `write` neither reads nor drops
    // the old contents, which may be uninitialised.
    unsafe { out.write(c) };
    ShoalFishStatus::Ok as i32
}

/// Initialises `fish` from `cfg` with the thesis's speed table: idle, zero
/// amplitudes, time 0. On success the storage holds a fish; on failure it
/// is left as it was (a fish stays that fish). `fish` may already hold a
/// fish (it is replaced). Returns `SHOAL_FISH_STATUS_OK` or the code of the
/// first field refused.
///
/// Needs about one controller's worth of stack (`SHOAL_FISH_WORDS * 8`
/// bytes) besides the storage: the controller is built on the stack, then
/// moved.
///
/// # Safety
///
/// `fish` is null or points to a whole `ShoalFish` (initialised or not) that
/// nothing else accesses during the call; `cfg` is null or points to a
/// readable `ShoalFishConfig`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_init(fish: *mut ShoalFish, cfg: *const ShoalFishConfig) -> i32 {
    if fish.is_null() || cfg.is_null() {
        return ShoalFishStatus::ErrNull as i32;
    }
    // SAFETY: `cfg` is non-null, aligned and valid for reading one
    // `ShoalFishConfig` (caller's contract); every bit pattern of its fields
    // (integers and floats) is valid, and the enumeration is a plain `u8`
    // checked by `to_config`. The value is copied out.
    let c = unsafe { cfg.read() };
    let cfg = match to_config(&c) {
        Ok(cfg) => cfg,
        Err(e) => return e as i32,
    };
    let slot = fish.cast::<Slot>();
    match Controller::new(cfg, SpeedTable::thesis()) {
        // SAFETY: `fish` is non-null and points to a whole `ShoalFish`
        // (caller's contract): 8-aligned and at least `size_of::<Slot>()`
        // bytes with `align_of::<Slot>() <= 8` (compile-time asserts), so
        // both fields of a `Slot` at its start are in bounds and aligned.
        // `write` does not read or drop the old bytes (uninitialised, or a
        // `Controller`, which has no destructor), and no reference to the
        // storage exists during the call (caller's contract). The magic
        // word is written after a valid controller is in place, in the
        // same call, with no return in between.
        Ok(controller) => unsafe {
            ptr::addr_of_mut!((*slot).fish).write(controller);
            ptr::addr_of_mut!((*slot).magic).write(MAGIC);
        },
        Err(e) => return code(&e) as i32,
    }
    ShoalFishStatus::Ok as i32
}

/// Resets an initialised fish to its state right after init, with the same
/// configuration, under a new session `epoch` (a reboot without re-reading
/// the configuration). Returns `SHOAL_FISH_STATUS_OK`, `_ERR_NULL` or
/// `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` is null or points to a whole `ShoalFish` with initialised bytes,
/// not accessed by anyone else during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_reset(fish: *mut ShoalFish, epoch: u8) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => {
            f.reset(epoch);
            ShoalFishStatus::Ok as i32
        }
        Err(e) => e as i32,
    }
}

/// One control tick at the fish's clock `now_us` (µs, monotone: an earlier
/// value counts as the last one): steps the CPG by whole control periods up
/// to `now_us`, processes the `rx_len` received bytes at `rx` (any chunking;
/// null means none), runs the link's timers and writes whole frames to `tx`
/// (at most `tx_cap` bytes; null means no room, frames stay queued; a
/// buffer of `SHOAL_FISH_MAX_WIRE` bytes always takes one frame,
/// `SHOAL_FISH_TX_BYTES` every queued one). Returns the joint angles and the
/// bytes written, with `status` `SHOAL_FISH_STATUS_OK`; or, doing nothing,
/// `_ERR_NULL` (null fish), `_ERR_UNINIT`, or `_ERR_ARGUMENT` (`rx`, `tx`
/// and the fish overlap). Never allocates; call it at least once per
/// control period.
///
/// # Safety
///
/// `fish` is null or points to a whole `ShoalFish` with initialised bytes,
/// not accessed by anyone else during the call; `rx` is null or readable
/// for `rx_len` bytes; `tx` is null or writable for `tx_cap` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_tick(
    fish: *mut ShoalFish,
    now_us: u64,
    rx: *const u8,
    rx_len: usize,
    tx: *mut u8,
    tx_cap: usize,
) -> ShoalFishTick {
    let fail = |s: ShoalFishStatus| ShoalFishTick {
        angles: [0.0; 3],
        tx_len: 0,
        status: s as i32,
    };
    let rx_len = if rx.is_null() { 0 } else { rx_len };
    let tx_cap = if tx.is_null() { 0 } else { tx_cap };
    let (f, r, t) = (fish as usize, rx as usize, tx as usize);
    let fish_len = size_of::<ShoalFish>();
    if overlaps(r, rx_len, t, tx_cap)
        || overlaps(f, fish_len, r, rx_len)
        || overlaps(f, fish_len, t, tx_cap)
    {
        return fail(ShoalFishStatus::ErrArgument);
    }
    // SAFETY: the caller's contract is `controller_mut`'s; `rx` and `tx` do
    // not overlap the storage (checked above), so the `&mut` to it is not
    // aliased by the buffers' slices.
    let f = match unsafe { controller_mut(fish) } {
        Ok(f) => f,
        Err(e) => return fail(e),
    };
    let rx: &[u8] = if rx_len == 0 {
        &[]
    } else {
        // SAFETY: `rx` is non-null (else `rx_len` is 0) and readable for
        // `rx_len` initialised bytes (caller's contract), `u8` needs no
        // alignment, a readable object is at most `isize::MAX` bytes, and
        // nothing writes it during the call: it overlaps neither `tx` nor
        // the fish (checked above) and the caller does not.
        unsafe { core::slice::from_raw_parts(rx, rx_len) }
    };
    let tx: &mut [u8] = if tx_cap == 0 {
        &mut []
    } else {
        // SAFETY: `tx` is non-null (else `tx_cap` is 0) and writable for
        // `tx_cap` bytes (caller's contract; the controller only writes
        // them, so their old contents may be anything initialised), `u8`
        // needs no alignment, and the slice is the only access to those
        // bytes during the call: they overlap neither `rx` nor the fish.
        unsafe { core::slice::from_raw_parts_mut(tx, tx_cap) }
    };
    let out = f.tick(now_us, rx, tx);
    ShoalFishTick {
        angles: out.angles,
        tx_len: out.tx_len,
        status: ShoalFishStatus::Ok as i32,
    }
}

/// Switches the formation coupling of eq. (4.9) on: gain `gamma` (1/s,
/// finite and positive), the `n` neighbour addresses at `neighbours` (at most
/// `SHOAL_FISH_NEIGHBOURS`, none equal to the fish's own or 255; null with
/// `n == 0` for none), and the phase `estimator` (a `ShoalFishEstimator`)
/// with its `latency_us` (dead reckoning only: the known delay from a
/// neighbour's sampling to the frame's arrival; ignored for hold). Phases
/// already received from neighbours that stay in the list are kept.
/// Returns `SHOAL_FISH_STATUS_OK` or the code of the refused value (the
/// coupling in force is then unchanged).
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`; `neighbours` is null or readable for
/// `n` bytes (and not inside the fish's storage: that is refused).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_set_coupling(
    fish: *mut ShoalFish,
    gamma: f32,
    neighbours: *const u8,
    n: usize,
    estimator: u8,
    latency_us: u32,
) -> i32 {
    let n_read = if neighbours.is_null() { 0 } else { n };
    if overlaps(
        fish as usize,
        size_of::<ShoalFish>(),
        neighbours as usize,
        n_read,
    ) {
        return ShoalFishStatus::ErrArgument as i32;
    }
    // SAFETY: the caller's contract is `controller_mut`'s; the neighbour
    // list does not overlap the storage (checked above).
    let f = match unsafe { controller_mut(fish) } {
        Ok(f) => f,
        Err(e) => return e as i32,
    };
    let estimator = match estimator {
        e if e == ShoalFishEstimator::Hold as u8 => Estimator::Hold,
        e if e == ShoalFishEstimator::DeadReckon as u8 => Estimator::DeadReckon { latency_us },
        _ => return ShoalFishStatus::ErrArgument as i32,
    };
    if n > SHOAL_FISH_NEIGHBOURS {
        return ShoalFishStatus::ErrTooManyNeighbours as i32;
    }
    let list: &[u8] = if n == 0 {
        &[]
    } else if neighbours.is_null() {
        return ShoalFishStatus::ErrNull as i32;
    } else {
        // SAFETY: `neighbours` is non-null and readable for `n` initialised
        // bytes (caller's contract), `n <= 6`, `u8` needs no alignment; the
        // bytes are only read (and copied before the call returns), and the
        // only memory written during the call is the fish's storage, which
        // they do not overlap (checked above).
        unsafe { core::slice::from_raw_parts(neighbours, n) }
    };
    status_of(f.set_coupling(gamma, list, estimator))
}

/// Switches on the formation coupling with a desired phase lag per
/// neighbour: joint 1's phase velocity gets
/// gamma * sum_j sin(phi_j - phi_i - lag_j), which locks phi_j - phi_i at
/// `lags[k]` (rad, finite) for `neighbours[k]`; lags of pi everywhere are
/// eq. (4.9), as `shoal_fish_set_coupling`. `n` addresses at `neighbours`
/// and `n` floats at `lags` (both null with `n == 0`); the other arguments
/// and the statuses as for `shoal_fish_set_coupling`, plus
/// `SHOAL_FISH_STATUS_ERR_ARGUMENT` for a non-finite lag or a `lags`
/// pointer not aligned for `float`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`; `neighbours` is null or readable for
/// `n` bytes, `lags` is null or readable for `n` floats (neither inside the
/// fish's storage: that is refused).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_set_lagged_coupling(
    fish: *mut ShoalFish,
    gamma: f32,
    neighbours: *const u8,
    lags: *const f32,
    n: usize,
    estimator: u8,
    latency_us: u32,
) -> i32 {
    let n_read = if neighbours.is_null() { 0 } else { n };
    let lag_bytes = if lags.is_null() {
        0
    } else {
        n.saturating_mul(size_of::<f32>())
    };
    if overlaps(
        fish as usize,
        size_of::<ShoalFish>(),
        neighbours as usize,
        n_read,
    ) || overlaps(
        fish as usize,
        size_of::<ShoalFish>(),
        lags as usize,
        lag_bytes,
    ) || !(lags as usize).is_multiple_of(core::mem::align_of::<f32>())
    {
        return ShoalFishStatus::ErrArgument as i32;
    }
    // SAFETY: the caller's contract is `controller_mut`'s; neither list
    // overlaps the storage (checked above).
    let f = match unsafe { controller_mut(fish) } {
        Ok(f) => f,
        Err(e) => return e as i32,
    };
    let estimator = match estimator {
        e if e == ShoalFishEstimator::Hold as u8 => Estimator::Hold,
        e if e == ShoalFishEstimator::DeadReckon as u8 => Estimator::DeadReckon { latency_us },
        _ => return ShoalFishStatus::ErrArgument as i32,
    };
    if n > SHOAL_FISH_NEIGHBOURS {
        return ShoalFishStatus::ErrTooManyNeighbours as i32;
    }
    let (list, lag_list): (&[u8], &[f32]) = if n == 0 {
        (&[], &[])
    } else if neighbours.is_null() || lags.is_null() {
        return ShoalFishStatus::ErrNull as i32;
    } else {
        // SAFETY: both pointers are non-null and readable for `n`
        // initialised elements (caller's contract), `n <= 6`; `u8` needs no
        // alignment and `lags` is aligned for `f32` (checked above); every
        // bit pattern is a valid `f32`; the elements are only read (copied
        // before the call returns), and the only memory written during the
        // call is the fish's storage, which they do not overlap (checked
        // above).
        unsafe {
            (
                core::slice::from_raw_parts(neighbours, n),
                core::slice::from_raw_parts(lags, n),
            )
        }
    };
    status_of(f.set_lagged_coupling(gamma, list, lag_list, estimator))
}

/// Switches the formation coupling off (the neighbour list is kept).
/// Returns `SHOAL_FISH_STATUS_OK`, `_ERR_NULL` or `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_clear_coupling(fish: *mut ShoalFish) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => {
            f.clear_coupling();
            ShoalFishStatus::Ok as i32
        }
        Err(e) => e as i32,
    }
}

/// Sets the battery voltage reported in heartbeats (V, 0..=12.75).
/// Returns `SHOAL_FISH_STATUS_OK`, `_ERR_BATTERY`, `_ERR_NULL` or
/// `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_set_battery(fish: *mut ShoalFish, volts: f32) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => status_of(f.set_battery(volts)),
        Err(e) => e as i32,
    }
}

/// Commands speed `nu` (Hz) and direction `x` (rad) through the transition
/// layer, as a SET_GAIT from the host would (for a pilot on the board);
/// the mode becomes swim. Returns `SHOAL_FISH_STATUS_OK`, `_ERR_REJECTED`
/// (outside the speed table or |x| too large; nothing changes), `_ERR_NULL`
/// or `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_command_gait(fish: *mut ShoalFish, nu: f32, x: f32) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => ack_status(f.command_gait(nu, x)),
        Err(e) => e as i32,
    }
}

/// Stops undulating, as a STOP from the host would (amplitudes decay to 0),
/// and goes idle. Returns `SHOAL_FISH_STATUS_OK`, `_ERR_NULL` or
/// `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_command_stop(fish: *mut ShoalFish) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => ack_status(f.command_stop()),
        Err(e) => e as i32,
    }
}

/// Passes the heading sensor's reading (an IMU or compass yaw, rad,
/// counter-clockwise positive, any finite value): call it before each
/// `shoal_fish_tick`, which uses the last reading given. Returns
/// `SHOAL_FISH_STATUS_OK`, `_ERR_HEADING` (not finite; the previous
/// reading stays), `_ERR_NULL` or `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_set_heading(fish: *mut ShoalFish, yaw: f32) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => status_of(f.set_heading(yaw)),
        Err(e) => e as i32,
    }
}

/// Switches the heading hold on, as a SET_HEADING from the host would: in
/// swim mode the offset becomes X = sat(-gain wrap(target - heading)),
/// clamped to +-`limit`, instead of the last gait's X. `target` (rad) any
/// finite heading; `gain` in (0, 50]; `limit` in (0, 1] rad. The loop is
/// stable for gain * kappa < 2 beta (docs/fish.md, "Heading hold"). A
/// STOP ends the hold. Returns `SHOAL_FISH_STATUS_OK`, `_ERR_HEADING`
/// (nothing changes), `_ERR_NULL` or `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_set_heading_hold(
    fish: *mut ShoalFish,
    target: f32,
    gain: f32,
    limit: f32,
) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => status_of(f.set_heading_hold(target, gain, limit)),
        Err(e) => e as i32,
    }
}

/// Switches the heading hold off (the last gait's X is in force again).
/// Returns `SHOAL_FISH_STATUS_OK`, `_ERR_NULL` or `_ERR_UNINIT`.
///
/// # Safety
///
/// `fish` as for `shoal_fish_tick`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_clear_heading_hold(fish: *mut ShoalFish) -> i32 {
    // SAFETY: the caller's contract is `controller_mut`'s.
    match unsafe { controller_mut(fish) } {
        Ok(f) => {
            f.clear_heading_hold();
            ShoalFishStatus::Ok as i32
        }
        Err(e) => e as i32,
    }
}

/// Writes a snapshot of `fish` to `out`: mode, commanded and measured gait,
/// phase, angles, amplitudes, coupling, link and decoder counters, with
/// `valid = 1`. A null or uninitialised fish gives an all-zero snapshot
/// with `valid = 0`; a null `out` does nothing.
///
/// # Safety
///
/// `fish` is null or points to a whole `ShoalFish` with initialised bytes,
/// not written by anyone during the call; `out` is null or writable for one
/// `ShoalFishStatusOut` and does not overlap the fish.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn shoal_fish_status(fish: *const ShoalFish, out: *mut ShoalFishStatusOut) {
    if out.is_null() {
        return;
    }
    // SAFETY: the caller's contract is `controller`'s.
    let s = match unsafe { controller(fish) } {
        Ok(f) => status_out(f),
        Err(_) => ShoalFishStatusOut::default(),
    };
    // SAFETY: `out` is non-null, aligned and writable for one
    // `ShoalFishStatusOut` (caller's contract), and the borrow of the fish
    // ended above, so writing cannot alias it even if the caller broke the
    // no-overlap rule; `write` does not read or drop the old bytes.
    unsafe { out.write(s) };
}

/// Bytes of a `ShoalFish` the controller actually uses on this target (the
/// magic word and the controller): at most `SHOAL_FISH_WORDS * 8`. For
/// firmware that wants to check or report its RAM use.
#[unsafe(no_mangle)]
pub extern "C" fn shoal_fish_storage_bytes() -> usize {
    size_of::<Slot>()
}
