//! One fish's decision logic in the obstacle-removal game (section 6.2.1):
//! its decision time, whether it follows or free-rides, and the update of
//! its personality after a task (eq. 6.4).
//!
//! `no_std` and heap-free: each robot runs this itself (in the thesis's
//! experiments the fish do not communicate, they only see whether others
//! push). The Monte Carlo engine ([`super::evolution`]) and the simulator's
//! obstacle scenario call the same methods.
//!
//! # Use on board
//!
//! ```
//! use shoal_games::obstacle::agent::{ObstacleFish, Role, UpdateRate};
//! use rand_xoshiro::{Xoshiro256PlusPlus, rand_core::SeedableRng};
//!
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
//! let mut me = ObstacleFish::new(0.5).unwrap();
//! let rate = UpdateRate::new(0.9).unwrap();
//! // 1. At the start of a task, draw the decision time (mean 1/s).
//! let t_d = me.decision_time(&mut rng);
//! // 2. If nobody has started pushing by t_d, I initiate; if I see an
//! //    initiator first, I follow with probability 1 - s, else free-ride.
//! let first_other: Option<f64> = Some(0.8); // observed by the robot
//! let role = me.role(t_d, first_other, &mut rng);
//! // 3. After the task (removed or not), only an initiator learns (eq. 6.4).
//! let removed = true;
//! me.after_task(role, removed, rate);
//! assert!(me.personality() > 0.0 && me.personality() <= 1.0);
//! # let _ = Role::Initiator;
//! ```

use num_traits::Float;
use rand_xoshiro::rand_core::Rng;

use super::task::{BOLD_ABOVE, SHY_BELOW};
use crate::GamesError;

/// Fixed-point scale of the initiation weight: s = 1 has weight 2^52.
pub const WEIGHT_ONE: u64 = 1 << 52;

/// Fixed-point scale of the follow threshold: probability 1 is 2^32, so a
/// 32-bit uniform `u` follows iff `u < threshold`.
pub const FOLLOW_ONE: u64 = 1 << 32;

/// The smallest personality eq. (6.4) can produce here: s(1 - lambda) is
/// floored at `f64::MIN_POSITIVE` so that s stays in (0, 1] (reaching it
/// takes more than 300 consecutive failed initiations).
pub const MIN_PERSONALITY: f64 = f64::MIN_POSITIVE;

/// 2^52 as f64: adding it to x in [0, 2^52] leaves round(x) in the low
/// mantissa bits.
const MAGIC: f64 = (1u64 << 52) as f64;

/// round(x) (nearest, ties to even) for x in [0, 2^52], exactly, by the
/// 2^52 trick: three instructions instead of a saturating float-to-int cast.
#[inline]
pub(crate) fn to_int_nearest(x: f64) -> u64 {
    (x + MAGIC).to_bits() - MAGIC.to_bits()
}

/// The strategy update rate lambda in (0, 1) of eq. (6.4), validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateRate {
    lambda: f64,
    keep: f64,
}

impl UpdateRate {
    /// lambda must be finite and in the open interval (0, 1) (eq. 6.4).
    pub fn new(lambda: f64) -> Result<Self, GamesError> {
        if lambda.is_finite() && lambda > 0.0 && lambda < 1.0 {
            Ok(Self {
                lambda,
                keep: 1.0 - lambda,
            })
        } else {
            Err(GamesError::InvalidUpdateRate(lambda))
        }
    }

    /// The value of lambda.
    pub fn get(&self) -> f64 {
        self.lambda
    }

    /// Eq. (6.4) on a bare personality: `r lambda + s (1 - lambda)`, r = 1
    /// on success, clamped to `[MIN_PERSONALITY, 1]` (the one formula of
    /// [`ObstacleFish::reinforce`]).
    #[inline]
    pub(crate) fn update(&self, s: f64, success: bool) -> f64 {
        let r = if success { self.lambda } else { 0.0 };
        (r + s * self.keep).clamp(MIN_PERSONALITY, 1.0)
    }
}

/// The role a fish takes in one task (section 6.1.2): the initiator and its
/// followers are C-players, free-riders are D-players.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Role {
    /// The fish whose decision time came first: it starts pushing.
    Initiator = 0,
    /// Pushes after seeing the initiator (probability 1 - s).
    Follower = 1,
    /// Waits for the others (probability s).
    FreeRider = 2,
}

impl Role {
    /// True for the C-players (initiator and followers), eq. (6.3).
    pub fn is_cooperator(self) -> bool {
        !matches!(self, Role::FreeRider)
    }
}

/// One fish of the obstacle game: its personality s in (0, 1] (section
/// 6.2.1) and two integer thresholds derived from it, kept in step so the
/// Monte Carlo engine samples with integer compares only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleFish {
    s: f64,
    weight: u64,
    follow: u64,
}

impl ObstacleFish {
    /// A fish with personality s in (0, 1]; the thesis starts every fish at
    /// 0.5 (section 6.2.2).
    pub fn new(s: f64) -> Result<Self, GamesError> {
        if s.is_finite() && s > 0.0 && s <= 1.0 {
            Ok(Self::from_valid(s))
        } else {
            Err(GamesError::InvalidPersonality(s))
        }
    }

    #[inline]
    pub(crate) fn from_valid(s: f64) -> Self {
        Self {
            s,
            weight: to_int_nearest(s * WEIGHT_ONE as f64),
            follow: to_int_nearest((1.0 - s) * FOLLOW_ONE as f64),
        }
    }

    /// The engine's initiator mark: the initiator never counts as a
    /// follower in the task it initiates. Every field is recomputed by the
    /// update of eq. (6.4) that ends the task.
    #[inline]
    pub(crate) fn mark_initiator(&mut self) {
        self.follow = 0;
    }

    /// The personality s_i (willingness to initiate, section 6.2.1).
    #[inline]
    pub fn personality(&self) -> f64 {
        self.s
    }

    /// Bold fish: s > 0.7 (section 6.2.1).
    #[inline]
    pub fn is_bold(&self) -> bool {
        self.s > BOLD_ABOVE
    }

    /// Shy fish: s < 0.3 (section 6.2.1).
    #[inline]
    pub fn is_shy(&self) -> bool {
        self.s < SHY_BELOW
    }

    /// The initiation weight round(s 2^52): fish i initiates with
    /// probability weight_i / sum of weights, which is the law of the
    /// minimum of the decision times (exponentials of rates s_i).
    #[inline]
    pub fn weight(&self) -> u64 {
        self.weight
    }

    /// The follow threshold round((1 - s) 2^32) (see [`Self::follows_draw`]).
    #[inline]
    pub fn follow_threshold(&self) -> u64 {
        self.follow
    }

    /// Probability 1 - s of following an initiator (section 6.2.1).
    #[inline]
    pub fn follow_probability(&self) -> f64 {
        1.0 - self.s
    }

    /// Decision time t_D ~ Exp(mean 1/s) by inversion of a uniform
    /// `u` in [0, 1): t_D = -ln(1 - u) / s (section 6.2.1).
    #[inline]
    pub fn decision_time_from_uniform(&self, u: f64) -> f64 {
        -Float::ln(1.0 - u) / self.s
    }

    /// Draws the decision time t_D ~ Exp(mean 1/s) (section 6.2.1) from 53
    /// random bits.
    pub fn decision_time<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        self.decision_time_from_uniform(u)
    }

    /// Follow-or-free-ride from one 32-bit uniform draw: follows iff
    /// `draw < round((1 - s) 2^32)`, i.e. with probability 1 - s up to
    /// 2^-33 (section 6.2.1).
    #[inline]
    pub fn follows_draw(&self, draw: u32) -> bool {
        u64::from(draw) < self.follow
    }

    /// The reaction to an observed initiator: [`Role::Follower`] with
    /// probability 1 - s, else [`Role::FreeRider`] (one `next_u32`).
    pub fn respond<R: Rng + ?Sized>(&self, rng: &mut R) -> Role {
        if self.follows_draw(rng.next_u32()) {
            Role::Follower
        } else {
            Role::FreeRider
        }
    }

    /// The role of this fish given its own decision time and the time at
    /// which it first saw another fish push (`None`: nobody yet). Draws one
    /// `next_u32` only when it has to choose between following and
    /// free-riding.
    pub fn role<R: Rng + ?Sized>(
        &self,
        own_time: f64,
        first_other: Option<f64>,
        rng: &mut R,
    ) -> Role {
        match first_other {
            Some(t) if t <= own_time => self.respond(rng),
            _ => Role::Initiator,
        }
    }

    /// Eq. (6.4) applied to this fish: s <- r lambda + s (1 - lambda) with
    /// r = 1 on success, 0 on failure (clamped to (0, 1] against rounding).
    #[inline]
    pub fn reinforce(&mut self, success: bool, rate: UpdateRate) {
        *self = Self::from_valid(rate.update(self.s, success));
    }

    /// After a task: only the initiator updates its personality (eq. 6.4).
    #[inline]
    pub fn after_task(&mut self, role: Role, success: bool, rate: UpdateRate) {
        if role == Role::Initiator {
            self.reinforce(success, rate);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    #[test]
    fn update_rule_eq_6_4() {
        let rate = UpdateRate::new(0.9).unwrap();
        let mut f = ObstacleFish::new(0.5).unwrap();
        f.reinforce(true, rate);
        assert!((f.personality() - (0.9 + 0.5 * 0.1)).abs() < 1e-15);
        f.reinforce(false, rate);
        assert!((f.personality() - 0.95 * 0.1).abs() < 1e-15);
        // Followers and free-riders do not learn.
        let before = f;
        f.after_task(Role::Follower, true, rate);
        f.after_task(Role::FreeRider, false, rate);
        assert_eq!(f, before);
        // s stays in (0, 1] under any sequence.
        for _ in 0..1000 {
            f.reinforce(false, rate);
        }
        assert!(f.personality() > 0.0);
        for _ in 0..1000 {
            f.reinforce(true, rate);
        }
        assert_eq!(f.personality(), 1.0);
        assert_eq!(f.weight(), WEIGHT_ONE);
        assert_eq!(f.follow_threshold(), 0);
    }

    #[test]
    fn derived_thresholds() {
        let f = ObstacleFish::new(0.25).unwrap();
        assert_eq!(f.weight(), WEIGHT_ONE / 4);
        assert_eq!(f.follow_threshold(), 3 * FOLLOW_ONE / 4);
        assert!(f.follows_draw((3 * FOLLOW_ONE / 4 - 1) as u32));
        assert!(!f.follows_draw((3 * FOLLOW_ONE / 4) as u32));
        assert!(f.is_shy() && !f.is_bold());
        assert!(ObstacleFish::new(0.71).unwrap().is_bold());
    }

    #[test]
    fn invalid_personality_and_rate() {
        for s in [0.0, -0.1, 1.0000001, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                ObstacleFish::new(s),
                Err(GamesError::InvalidPersonality(_))
            ));
        }
        for l in [0.0, 1.0, -0.5, f64::NAN] {
            assert!(UpdateRate::new(l).is_err());
        }
    }

    #[test]
    fn decision_time_is_exponential_with_mean_one_over_s() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let f = ObstacleFish::new(0.25).unwrap();
        let n = 200_000;
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        for _ in 0..n {
            let t = f.decision_time(&mut rng);
            sum += t;
            sum2 += t * t;
        }
        let mean = sum / n as f64;
        let var = sum2 / n as f64 - mean * mean;
        // mean 4, sd 4: standard error 4/sqrt(n) ~ 0.009; 5 sigma.
        assert!((mean - 4.0).abs() < 0.045, "mean {mean}");
        assert!((var - 16.0).abs() < 0.8, "var {var}");
    }

    #[test]
    fn respond_follows_with_probability_one_minus_s() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let f = ObstacleFish::new(0.3).unwrap();
        let n = 200_000;
        let k = (0..n)
            .filter(|_| f.respond(&mut rng) == Role::Follower)
            .count();
        let p = k as f64 / n as f64;
        // sd sqrt(0.21/n) ~ 0.001; 5 sigma.
        assert!((p - 0.7).abs() < 0.0052, "p {p}");
        assert_eq!(f.role(1.0, None, &mut rng), Role::Initiator);
        assert_eq!(f.role(1.0, Some(2.0), &mut rng), Role::Initiator);
    }
}
