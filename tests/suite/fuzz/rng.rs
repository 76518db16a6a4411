//! A seeded generator (SplitMix64, Steele, Lea and Flood 2014): every case is one `u64` seed,
//! so a failure is reproduced by that seed alone, on any machine.

/// The generator of one case.
pub(crate) struct Rng(u64);

/// Values that break careless code: zeros, signs, non-finite, extremes of f32.
pub(crate) const WEIRD: &[f32] = &[
    0.0,
    -0.0,
    -1.0,
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    1e30,
    -1e30,
    1e-30,
    f32::MAX,
    f32::MIN_POSITIVE,
    1e-45,
    1e9,
    -1e9,
];

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    /// Uniform in `lo..hi`.
    pub(crate) fn range(&mut self, lo: f32, hi: f32) -> f32 {
        let u = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        lo + (hi - lo) * u
    }

    /// True with probability `p`.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64) < p
    }

    pub(crate) fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len() as u64) as usize]
    }

    pub(crate) fn weird(&mut self) -> f32 {
        *self.pick(WEIRD)
    }

    /// A sensible number most of the time, a weird one sometimes.
    pub(crate) fn mostly(&mut self, lo: f32, hi: f32, p_weird: f64) -> f32 {
        if self.chance(p_weird) { self.weird() } else { self.range(lo, hi) }
    }
}

/// Outcome counters, printed by the large run: how many cases reached each branch.
pub(crate) mod tally {
    use std::sync::atomic::{AtomicU64, Ordering};

    pub(crate) static SCENE_REJECTED: AtomicU64 = AtomicU64::new(0);
    pub(crate) static SCENE_SIMULATED: AtomicU64 = AtomicU64::new(0);
    pub(crate) static SCENE_DIVERGED: AtomicU64 = AtomicU64::new(0);
    pub(crate) static SCRIPT_REJECTED: AtomicU64 = AtomicU64::new(0);
    pub(crate) static API_CALLS: AtomicU64 = AtomicU64::new(0);
    pub(crate) static API_ERRORS: AtomicU64 = AtomicU64::new(0);
    pub(crate) static API_DIVERGED: AtomicU64 = AtomicU64::new(0);
    pub(crate) static ENERGY_CHECKS: AtomicU64 = AtomicU64::new(0);
    pub(crate) static LINKS_CUT: AtomicU64 = AtomicU64::new(0);
    pub(crate) static API_REFUSED_MATERIALS: AtomicU64 = AtomicU64::new(0);
    pub(crate) static SCRIPT_REFUSED_MATERIALS: AtomicU64 = AtomicU64::new(0);

    pub(crate) fn add(counter: &AtomicU64, n: u64) {
        counter.fetch_add(n, Ordering::Relaxed);
    }

    pub(crate) fn summary() -> String {
        let g = |c: &AtomicU64| c.load(Ordering::Relaxed);
        format!(
            "scenes rejected {} / simulated {} (diverged {}); scripts rejected {}; API calls {} (errors {}, diverged {}), energy checks {}, links cut {}; invalid materials refused: {} scenes, {} scripts",
            g(&SCENE_REJECTED),
            g(&SCENE_SIMULATED),
            g(&SCENE_DIVERGED),
            g(&SCRIPT_REJECTED),
            g(&API_CALLS),
            g(&API_ERRORS),
            g(&API_DIVERGED),
            g(&ENERGY_CHECKS),
            g(&LINKS_CUT),
            g(&API_REFUSED_MATERIALS),
            g(&SCRIPT_REFUSED_MATERIALS)
        )
    }
}
