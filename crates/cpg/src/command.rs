//! The inputs and the state shared by both CPG models, and the [`Cpg`] trait.

use crate::Real;
use crate::error::{CpgError, Result, finite, non_negative, positive};
use crate::step::{MAX_FREQ, MAX_GAIN, MAX_INPUT, MAX_STATE, MIN_GAIN, TimeStep, in_range};

/// The compile-time check N >= 2 (section 3.1.1: a CPG couples at least two
/// oscillators). Evaluated when a constructor is instantiated, so
/// `LinearCpg::<f64, 1>::new` does not compile.
macro_rules! assert_joints {
    ($n:expr) => {
        const {
            assert!(
                $n >= 2,
                "a CPG needs at least 2 joints (N >= 2, section 3.1.1)"
            )
        }
    };
}
pub(crate) use assert_joints;

/// nu: finite, 0 <= nu <= [`MAX_FREQ`].
fn check_freq<T: Real>(freq: T) -> Result<T> {
    non_negative("frequency", freq)?;
    in_range("frequency", freq, 0.0, MAX_FREQ)
}

/// R_i: finite, 0 <= R_i <= [`MAX_INPUT`].
fn check_amplitude<T: Real>(a: T) -> Result<T> {
    non_negative("amplitude", a)?;
    in_range("amplitude", a, 0.0, MAX_INPUT)
}

/// X_i or a bias: finite, |v| <= [`MAX_INPUT`].
fn check_angle<T: Real>(what: &'static str, v: T) -> Result<T> {
    finite(what, v)?;
    in_range(what, v, -MAX_INPUT, MAX_INPUT)
}

/// The inputs of a CPG (the "specific control inputs" of section 3.1.4):
/// desired frequency nu (Hz), amplitudes R_i (rad), offsets X_i (rad) and the
/// phase biases.
///
/// The phase biases are stored as a *pattern* psi_i = desired (phi_i - phi_1),
/// and the pairwise bias of eq. (3.3) is varphi_ij = psi_j - psi_i (the
/// desired phi_j - phi_i, eq. 3.10). The three conditions of section 3.1.1
/// (varphi_ii = 0, varphi_ij = -varphi_ji, varphi_ik + varphi_kj = varphi_ij)
/// therefore hold by construction: inconsistent biases cannot be expressed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<T, const N: usize> {
    freq: T,
    amplitudes: [T; N],
    offsets: [T; N],
    pattern: [T; N],
}

impl<T: Real, const N: usize> Command<T, N> {
    /// Builds a command from the biases relative to joint 1,
    /// `biases = [varphi_12, ..., varphi_1N]` (`N - 1` values, the desired
    /// phi_j - phi_1), as on the command line and in the speed table.
    ///
    /// Errors: wrong length, NaN/infinite values, negative frequency or
    /// amplitude, nu > [`MAX_FREQ`](crate::step::MAX_FREQ), |R_i|, |X_i| or
    /// |bias| > [`MAX_INPUT`](crate::step::MAX_INPUT). `N < 2` does not
    /// compile:
    ///
    /// ```compile_fail,E0080
    /// let c = shoal_cpg::Command::<f64, 1>::new(1.0, [0.5], [0.0], &[]);
    /// ```
    pub fn new(freq: T, amplitudes: [T; N], offsets: [T; N], biases: &[T]) -> Result<Self> {
        assert_joints!(N);
        if biases.len() != N - 1 {
            return Err(CpgError::Length {
                what: "phase biases (varphi_12..varphi_1N)",
                expected: N - 1,
                got: biases.len(),
            });
        }
        let mut pattern = [T::zero(); N];
        pattern[1..].copy_from_slice(biases);
        Self::from_pattern(freq, amplitudes, offsets, pattern)
    }

    /// Builds a command from a full pattern psi (only the differences
    /// psi_j - psi_i matter; `pattern[0]` is normally 0), validated like
    /// [`new`](Self::new) (|psi_i| <= [`MAX_INPUT`](crate::step::MAX_INPUT)).
    /// `N < 2` does not compile:
    ///
    /// ```compile_fail,E0080
    /// let c = shoal_cpg::Command::<f32, 1>::from_pattern(1.0, [0.5], [0.0], [0.0]);
    /// ```
    pub fn from_pattern(
        freq: T,
        amplitudes: [T; N],
        offsets: [T; N],
        pattern: [T; N],
    ) -> Result<Self> {
        assert_joints!(N);
        check_freq(freq)?;
        for &a in &amplitudes {
            check_amplitude(a)?;
        }
        for &x in &offsets {
            check_angle("offset", x)?;
        }
        for &p in &pattern {
            check_angle("phase bias", p)?;
        }
        Ok(Self {
            freq,
            amplitudes,
            offsets,
            pattern,
        })
    }

    /// The same amplitude, zero offsets and the given biases (a convenience).
    pub fn uniform(freq: T, amplitude: T, biases: &[T]) -> Result<Self> {
        Self::new(freq, [amplitude; N], [T::zero(); N], biases)
    }

    /// Desired frequency nu (Hz).
    pub fn freq(&self) -> T {
        self.freq
    }
    /// Desired phase velocity 2 pi nu (rad/s).
    pub fn omega(&self) -> T {
        T::TAU() * self.freq
    }
    /// Desired amplitudes R_i (rad).
    pub fn amplitudes(&self) -> &[T; N] {
        &self.amplitudes
    }
    /// Desired offsets X_i (rad).
    pub fn offsets(&self) -> &[T; N] {
        &self.offsets
    }
    /// The pattern psi_i = desired phi_i - phi_1.
    pub fn pattern(&self) -> &[T; N] {
        &self.pattern
    }
    /// The pairwise bias varphi_ij = desired phi_j - phi_i (eq. 3.3, 0-based
    /// indices).
    pub fn bias(&self, i: usize, j: usize) -> T {
        self.pattern[j] - self.pattern[i]
    }
    /// Replaces the frequency (validated like [`new`](Self::new)).
    pub fn with_freq(mut self, freq: T) -> Result<Self> {
        self.freq = check_freq(freq)?;
        Ok(self)
    }
    /// Replaces the amplitudes (validated like [`new`](Self::new)).
    pub fn with_amplitudes(mut self, amplitudes: [T; N]) -> Result<Self> {
        for &a in &amplitudes {
            check_amplitude(a)?;
        }
        self.amplitudes = amplitudes;
        Ok(self)
    }
    /// Replaces the offsets (validated like [`new`](Self::new)).
    pub fn with_offsets(mut self, offsets: [T; N]) -> Result<Self> {
        for &x in &offsets {
            check_angle("offset", x)?;
        }
        self.offsets = offsets;
        Ok(self)
    }
    /// Replaces the biases relative to joint 1 (`N - 1` values, validated).
    pub fn with_biases(self, biases: &[T]) -> Result<Self> {
        Self::new(self.freq, self.amplitudes, self.offsets, biases)
    }
}

/// alpha = beta = 11.68 nu (eqs. 3.11-3.12), per Hz.
pub const ALPHA_PER_HZ: f64 = 11.68;
/// mu = 5.84 nu (eq. 3.13), per Hz.
pub const MU_PER_HZ: f64 = 5.84;

/// The structural parameters alpha, beta, mu of the linear CPG (section
/// 3.1.3). `None` means "follow the frequency" (eqs. 3.11-3.13); `Some`
/// overrides that parameter with a fixed value (1/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gains<T> {
    /// Amplitude gain alpha (eq. 3.5); default 11.68 nu.
    pub alpha: Option<T>,
    /// Offset gain beta (eq. 3.6); default 11.68 nu.
    pub beta: Option<T>,
    /// Phase coupling gain mu (eq. 3.3); default 5.84 nu.
    pub mu: Option<T>,
}

impl<T: Real> Gains<T> {
    /// The thesis's choice: all three follow the frequency (eqs. 3.11-3.13).
    pub fn thesis() -> Self {
        Self {
            alpha: None,
            beta: None,
            mu: None,
        }
    }
    /// Fixed values of all three (e.g. chapter 4: alpha = beta = 8.72/s,
    /// mu = 4.36/s).
    pub fn fixed(alpha: T, beta: T, mu: T) -> Self {
        Self {
            alpha: Some(alpha),
            beta: Some(beta),
            mu: Some(mu),
        }
    }
    /// Resolves (alpha, beta, mu) for the frequency `freq` (Hz) (eqs.
    /// 3.11-3.13 unless overridden); each must come out finite and positive
    /// (`NotFinite`, `NotPositive`, e.g. nu = 0 with the thesis's gains) and
    /// within [[`MIN_GAIN`](crate::step::MIN_GAIN),
    /// [`MAX_GAIN`](crate::step::MAX_GAIN)] = [1e-6, 1e6] 1/s
    /// (`OutOfRange`), the range in which every exact step is finite.
    pub fn resolve(&self, freq: T) -> Result<(T, T, T)> {
        let a = self.alpha.unwrap_or(T::of(ALPHA_PER_HZ) * freq);
        let b = self.beta.unwrap_or(T::of(ALPHA_PER_HZ) * freq);
        let m = self.mu.unwrap_or(T::of(MU_PER_HZ) * freq);
        let gain = |what: &'static str, g: T| {
            positive(what, g)?;
            in_range(what, g, MIN_GAIN, MAX_GAIN)
        };
        Ok((
            gain("alpha (11.68 nu unless overridden)", a)?,
            gain("beta (11.68 nu unless overridden)", b)?,
            gain("mu (5.84 nu unless overridden)", m)?,
        ))
    }
}

/// The state of an N-joint CPG: amplitudes r_i and their rates, offsets x_i
/// and their rates, phases phi_i and phase velocities (eqs. 3.5-3.7). For
/// Ijspeert's model (eq. 3.16, first order in phi) `dphi` is the value of
/// the right-hand side, not an independent state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpgState<T, const N: usize> {
    /// Amplitudes r_i (rad).
    pub r: [T; N],
    /// Amplitude rates r_i' (rad/s).
    pub dr: [T; N],
    /// Offsets x_i (rad).
    pub x: [T; N],
    /// Offset rates x_i' (rad/s).
    pub dx: [T; N],
    /// Phases phi_i (rad, not wrapped).
    pub phi: [T; N],
    /// Phase velocities phi_i' (rad/s).
    pub dphi: [T; N],
}

impl<T: Real, const N: usize> Default for CpgState<T, N> {
    fn default() -> Self {
        Self::zero()
    }
}

impl<T: Real, const N: usize> CpgState<T, N> {
    /// The zero state (all amplitudes, offsets, phases and rates 0), the
    /// initial state of the acceptance runs.
    pub fn zero() -> Self {
        let z = [T::zero(); N];
        Self {
            r: z,
            dr: z,
            x: z,
            dx: z,
            phi: z,
            dphi: z,
        }
    }
    /// Outputs theta_i = x_i + r_i cos(phi_i) (eq. 3.4), with
    /// [`Real::sin_cos_fast`] (`f64`: absolute error < 3e-16; `f32`:
    /// computed in `f32`, <= 0.79 ulp).
    #[inline]
    pub fn theta(&self) -> [T; N] {
        let cos = T::cos_array(&self.phi);
        let mut out = [T::zero(); N];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.x[i] + self.r[i] * cos[i];
        }
        out
    }
    /// Output rates theta_i' = x_i' + r_i' cos(phi_i) - r_i phi_i' sin(phi_i).
    pub fn theta_dot(&self) -> [T; N] {
        let mut out = [T::zero(); N];
        for (i, o) in out.iter_mut().enumerate() {
            let (s, c) = self.phi[i].sin_cos_fast();
            *o = self.dx[i] + self.dr[i] * c - self.r[i] * self.dphi[i] * s;
        }
        out
    }
    /// Checks that every component is finite and at most
    /// [`MAX_STATE`](crate::step::MAX_STATE) = 1e15 in magnitude.
    pub fn validate(&self) -> Result<()> {
        for arr in [&self.r, &self.dr, &self.x, &self.dx, &self.phi, &self.dphi] {
            for &v in arr.iter() {
                finite("state component", v)?;
                in_range("state component", v, -MAX_STATE, MAX_STATE)?;
            }
        }
        Ok(())
    }
    /// Subtracts the same multiple of 2 pi from every phase so that phi_1
    /// lies in [0, 2 pi). Phase *differences* (which the linear coupling of
    /// eq. 3.3 sees) and every output theta_i are unchanged (up to the
    /// rounding of 2 pi k); use it on long runs in `f32`, where unbounded
    /// phases lose precision and, beyond 1e4 rad, leave the fast path of
    /// [`sin_cos_f32`](crate::real::sin_cos_f32). On firmware, calling it
    /// every tick is cheap (one division, one floor and N subtractions when
    /// phi_1 has left [0, 2 pi), otherwise nothing is changed).
    pub fn wrap_phases(&mut self) {
        let tau = T::TAU();
        let k = (self.phi[0] / tau).floor();
        if k != T::zero() && k.is_finite() {
            for p in self.phi.iter_mut() {
                *p = *p - k * tau;
            }
        }
    }
}

/// A central pattern generator of N joints: the common interface of the
/// linear CPG (eqs. 3.5-3.8) and Ijspeert's CPG (eqs. 3.16-3.19).
///
/// Stepping never allocates. `step_corrected` adds a per-joint correction
/// `delta_i` (rad/s) to the desired phase velocity, held constant over the
/// step (zero-order hold): for the linear CPG, 2 pi nu becomes
/// 2 pi nu + delta_i in the damping term of eq. (3.3), which is how the
/// inter-fish coupling of eq. (4.9) enters (delta_1 = -gamma sum_j
/// sin(phi_i1 - phi_j1), delta_2 = delta_3 = 0); for Ijspeert's CPG,
/// omega_i becomes omega_i + delta_i in eq. (3.16).
pub trait Cpg<T: Real, const N: usize> {
    /// Replaces the inputs (a step change: the state stays continuous).
    fn set_command(&mut self, command: Command<T, N>) -> Result<()>;
    /// The current inputs.
    fn command(&self) -> &Command<T, N>;
    /// Advances by `dt` seconds with no phase-velocity correction.
    fn step(&mut self, dt: T) -> Result<()> {
        self.step_corrected(dt, &[T::zero(); N])
    }
    /// Advances by `dt` seconds with the desired phase velocity of joint i
    /// raised by `correction[i]` (rad/s) during the step. Errors (the CPG
    /// is then unchanged): `dt` not accepted by
    /// [`TimeStep::new`](crate::TimeStep::new) (finite, 0 < dt <= 1000 s),
    /// a correction entry NaN/infinite or beyond +-1e6 rad/s. The
    /// infallible form of the linear CPG is
    /// [`LinearCpg::advance`](crate::LinearCpg::advance).
    fn step_corrected(&mut self, dt: T, correction: &[T; N]) -> Result<()>;
    /// The full state (amplitudes, offsets, phases and their rates).
    fn state(&self) -> CpgState<T, N>;
    /// Replaces the state (validated by [`CpgState::validate`]: every
    /// component finite and at most 1e15 in magnitude).
    fn set_state(&mut self, state: CpgState<T, N>) -> Result<()>;
    /// Time since construction (sum of the steps, s).
    fn time(&self) -> T;
    /// Outputs theta_i (eq. 3.4 / 3.19).
    fn theta(&self) -> [T; N] {
        self.state().theta()
    }
    /// Output rates theta_i'.
    fn theta_dot(&self) -> [T; N] {
        self.state().theta_dot()
    }
    /// Phases phi_i.
    fn phases(&self) -> [T; N] {
        self.state().phi
    }
    /// Phase velocities phi_i'.
    fn phase_velocities(&self) -> [T; N] {
        self.state().dphi
    }
    /// Amplitudes r_i.
    fn amplitudes(&self) -> [T; N] {
        self.state().r
    }
    /// Offsets x_i.
    fn offsets(&self) -> [T; N] {
        self.state().x
    }
}

/// Validates a time step ([`TimeStep::new`]).
pub(crate) fn check_dt<T: Real>(dt: T) -> Result<T> {
    TimeStep::new(dt).map(TimeStep::get)
}

/// Validates a correction vector: every entry finite, |delta_i| <=
/// [`MAX_INPUT`].
pub(crate) fn check_correction<T: Real, const N: usize>(c: &[T; N]) -> Result<()> {
    for &v in c {
        finite("phase-velocity correction", v)?;
        in_range("phase-velocity correction", v, -MAX_INPUT, MAX_INPUT)?;
    }
    Ok(())
}

/// The correction `advance` uses: NaN/inf entries become 0 and the others
/// are clamped to +-`max` (= [`MAX_INPUT`] in `T`); a vector
/// [`check_correction`] accepts is returned unchanged (so `advance` and
/// `step_corrected` agree bit for bit).
#[inline]
pub(crate) fn sanitize_correction<T: Real, const N: usize>(c: &[T; N], max: T) -> [T; N] {
    let mut out = *c;
    for v in out.iter_mut() {
        *v = if v.is_finite() {
            v.max(-max).min(max)
        } else {
            T::zero()
        };
    }
    out
}
