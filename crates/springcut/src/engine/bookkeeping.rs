//! What both engines track the same way besides their arrays: whether the accelerations and
//! the reach still describe the state ([`Freshness`]), and the sleep clock ([`SleepClock`],
//! `shaders/advance_clock.wgsl`'s host side). The CPU engine keeps both; the GPU engine keeps
//! the freshness and reads its clock from the device's step status, judging it by the same
//! rules.

use crate::snapshot::EngineState;

/// Whether what the force passes ([`crate::passes::forces`]) derive from the state is current.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Freshness {
    /// The accelerations no longer describe the state: the next step recomputes them first.
    stale: bool,
    /// The reach bounds the current links (the blade's culling may trust it).
    reach_valid: bool,
}

impl Freshness {
    /// A new engine's: nothing derived yet.
    pub(crate) const NEW: Self = Self { stale: true, reach_valid: false };

    /// The freshness a snapshot's engine state recorded.
    pub(crate) fn of(state: &EngineState) -> Self {
        Self { stale: state.stale, reach_valid: state.reach_valid }
    }

    /// Whether the next step must first run the force passes.
    pub(crate) fn stale(self) -> bool {
        self.stale
    }

    /// Whether the reach bounds the current links.
    pub(crate) fn reach_valid(self) -> bool {
        self.reach_valid
    }

    /// The force passes ran on the current state (as every step ends with them).
    pub(crate) fn refreshed(&mut self) {
        *self = Self { stale: false, reach_valid: true };
    }

    /// The forces changed (links cut, user forces replaced, bins woken); a cut only removes
    /// links, so the reach stays a valid bound.
    pub(crate) fn forces_changed(&mut self) {
        self.stale = true;
    }

    /// The host replaced positions or topology: neither accelerations nor reach describe them.
    pub(crate) fn state_replaced(&mut self) {
        *self = Self::NEW;
    }
}

/// The sleep clock: steps counted, the bins asleep in the last step, and each bin's last step
/// with motion (a bin is the pieces whose label is its index modulo 32).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct SleepClock {
    pub(crate) clock: u32,
    pub(crate) asleep: u32,
    pub(crate) last_moved: [u32; 32],
}

impl SleepClock {
    /// A new engine's: no step counted, every bin awake.
    pub(crate) const NEW: Self = Self { clock: 0, asleep: 0, last_moved: [0; 32] };

    /// The clock a snapshot's engine state recorded.
    pub(crate) fn of(state: &EngineState) -> Self {
        Self { clock: state.clock, asleep: state.asleep, last_moved: state.last_moved }
    }

    /// Every bin awake and just moved as of step `steps` (the facade's count, which includes
    /// the steps it skipped while everything slept).
    pub(crate) fn woken(steps: u64) -> Self {
        let clock = steps as u32;
        Self { clock, asleep: 0, last_moved: [clock; 32] }
    }

    /// `shaders/advance_clock.wgsl`: counts the step and decides which bins sleep during it —
    /// those quiet for more than `quiet` steps while sleeping is on (`sleep_speed > 0`); with
    /// `all_or_none` (the solvers that couple every particle) only all of them at once.
    pub(crate) fn advance(&mut self, sleep_speed: f32, quiet: u32, all_or_none: bool) {
        self.clock += 1;
        let mut asleep = 0u32;
        if sleep_speed > 0.0 {
            for b in 0..32 {
                if self.clock - self.last_moved[b] > quiet {
                    asleep |= 1 << b;
                }
            }
            if all_or_none && asleep != u32::MAX {
                asleep = 0;
            }
        }
        self.asleep = asleep;
    }

    /// The bins of `moving` moved in the step just counted: they stay awake for the next ones.
    pub(crate) fn moved(&mut self, moving: u32) {
        for b in 0..32 {
            if moving & (1 << b) != 0 {
                self.last_moved[b] = self.clock;
            }
        }
    }

    /// Whether every bin sleeps.
    pub(crate) fn all_asleep(&self) -> bool {
        self.asleep == u32::MAX
    }

    /// Steps after this one until every bin sleeps ([`SleepClock::advance`]: a bin sleeps at
    /// the step `now` where `now - last_moved > quiet`) if no particle moves again; later
    /// motion only delays it. The GPU engine records no step past it.
    #[cfg(feature = "gpu")]
    pub(crate) fn steps_until_all_asleep(&self, quiet: u32) -> u64 {
        let at = self.last_moved.iter().map(|&t| t as u64).max().unwrap_or(0) + quiet as u64 + 1;
        at.saturating_sub(self.clock as u64)
    }
}

/// An engine state of no particles holding `fresh` and `clock`: what an engine's export
/// completes with its arrays (`EngineState { pos, .., ..recorded(fresh, clock) }`), so that
/// both write the bookkeeping into a snapshot the same way.
pub(crate) fn recorded(fresh: Freshness, clock: SleepClock) -> EngineState {
    let none = || std::array::from_fn(|_| Vec::new());
    EngineState {
        pos: none(),
        vel: none(),
        masks: Vec::new(),
        flags: Vec::new(),
        labels: Vec::new(),
        acc: none(),
        reach: Vec::new(),
        stale: fresh.stale,
        reach_valid: fresh.reach_valid,
        clock: clock.clock,
        asleep: clock.asleep,
        last_moved: clock.last_moved,
    }
}
