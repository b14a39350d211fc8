//! The inputs and the state shared by both CPG models, and the [`Cpg`] trait.

use crate::Real;
use crate::error::{CpgError, Result, finite, non_negative, positive};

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
    /// Errors: `N < 2`, wrong length, NaN/infinite values, negative
    /// frequency or amplitude.
    pub fn new(freq: T, amplitudes: [T; N], offsets: [T; N], biases: &[T]) -> Result<Self> {
        if N < 2 {
            return Err(CpgError::TooFewJoints(N));
        }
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
    /// psi_j - psi_i matter; `pattern[0]` is normally 0).
    pub fn from_pattern(
        freq: T,
        amplitudes: [T; N],
        offsets: [T; N],
        pattern: [T; N],
    ) -> Result<Self> {
        if N < 2 {
            return Err(CpgError::TooFewJoints(N));
        }
        non_negative("frequency", freq)?;
        for &a in &amplitudes {
            non_negative("amplitude", a)?;
        }
        for &x in &offsets {
            finite("offset", x)?;
        }
        for &p in &pattern {
            finite("phase bias", p)?;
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
    /// Replaces the frequency (validated).
    pub fn with_freq(mut self, freq: T) -> Result<Self> {
        self.freq = non_negative("frequency", freq)?;
        Ok(self)
    }
    /// Replaces the amplitudes (validated).
    pub fn with_amplitudes(mut self, amplitudes: [T; N]) -> Result<Self> {
        for &a in &amplitudes {
            non_negative("amplitude", a)?;
        }
        self.amplitudes = amplitudes;
        Ok(self)
    }
    /// Replaces the offsets (validated).
    pub fn with_offsets(mut self, offsets: [T; N]) -> Result<Self> {
        for &x in &offsets {
            finite("offset", x)?;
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
    /// Resolves (alpha, beta, mu) for the frequency `freq` (Hz); each must
    /// come out finite and positive.
    pub fn resolve(&self, freq: T) -> Result<(T, T, T)> {
        let a = self.alpha.unwrap_or(T::of(ALPHA_PER_HZ) * freq);
        let b = self.beta.unwrap_or(T::of(ALPHA_PER_HZ) * freq);
        let m = self.mu.unwrap_or(T::of(MU_PER_HZ) * freq);
        Ok((
            positive("alpha (11.68 nu unless overridden)", a)?,
            positive("beta (11.68 nu unless overridden)", b)?,
            positive("mu (5.84 nu unless overridden)", m)?,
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
    /// [`sin_cos_f64`](crate::real::sin_cos_f64) (absolute error < 3e-16).
    pub fn theta(&self) -> [T; N] {
        let mut out = [T::zero(); N];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.x[i] + self.r[i] * self.phi[i].sin_cos_fast().1;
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
    /// Checks that every component is finite.
    pub fn validate(&self) -> Result<()> {
        for arr in [&self.r, &self.dr, &self.x, &self.dx, &self.phi, &self.dphi] {
            for &v in arr.iter() {
                finite("state component", v)?;
            }
        }
        Ok(())
    }
    /// Subtracts the same multiple of 2 pi from every phase so that phi_1
    /// lies in [0, 2 pi). Phase *differences* (which the linear coupling of
    /// eq. 3.3 sees) and every output theta_i are unchanged; use it on long
    /// runs in `f32`, where unbounded phases lose precision.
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
    /// raised by `correction[i]` (rad/s) during the step.
    fn step_corrected(&mut self, dt: T, correction: &[T; N]) -> Result<()>;
    /// The full state (amplitudes, offsets, phases and their rates).
    fn state(&self) -> CpgState<T, N>;
    /// Replaces the state (validated: every component finite).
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

/// Validates a time step: finite and positive.
pub(crate) fn check_dt<T: Real>(dt: T) -> Result<T> {
    positive("time step dt", dt)
}

/// Validates a correction vector: every entry finite.
pub(crate) fn check_correction<T: Real, const N: usize>(c: &[T; N]) -> Result<()> {
    for &v in c {
        finite("phase-velocity correction", v)?;
    }
    Ok(())
}
