//! Ijspeert's CPG (eqs. 3.16-3.19), integrated with RK4, for the comparison
//! of section 3.3.1.

use crate::Real;
use crate::command::{Command, Cpg, CpgState, assert_joints, check_correction, check_dt};
use crate::error::{Result, non_negative, positive};
use crate::linear::{axpy, rk4_combine};
use crate::step::{MAX_GAIN, in_range};

/// The constants of Ijspeert's model: gains a_r, a_x (rad/s, eqs. 3.17-3.18)
/// and the uniform coupling weight w_ij = w for i != j (1/s, eq. 3.16).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IjspeertParams<T> {
    /// Amplitude gain a_r (thesis: 20 rad/s).
    pub a_r: T,
    /// Offset gain a_x (thesis: 20 rad/s).
    pub a_x: T,
    /// Coupling weight w_ij, i != j (thesis: 5/s).
    pub w: T,
}

impl<T: Real> Default for IjspeertParams<T> {
    /// The values of section 3.3.1: a_r = a_x = 20, w_ij = 5.
    fn default() -> Self {
        Self {
            a_r: T::of(20.0),
            a_x: T::of(20.0),
            w: T::of(5.0),
        }
    }
}

impl<T: Real> IjspeertParams<T> {
    /// Checks a_r, a_x in (0, [`MAX_GAIN`]] and w in [0, [`MAX_GAIN`]]
    /// (all finite; the same bound as the linear CPG's gains, 1e6). RK4 is
    /// stable only for dt times the largest gain below ~2.7: a simulation
    /// whose state becomes non-finite fails with
    /// [`CpgError::Diverged`](crate::CpgError::Diverged).
    pub fn validate(&self) -> Result<()> {
        positive("a_r", self.a_r)?;
        in_range("a_r", self.a_r, 0.0, MAX_GAIN)?;
        positive("a_x", self.a_x)?;
        in_range("a_x", self.a_x, 0.0, MAX_GAIN)?;
        non_negative("coupling weight w", self.w)?;
        in_range("coupling weight w", self.w, 0.0, MAX_GAIN)?;
        Ok(())
    }
}

/// Ijspeert's CPG (eqs. 3.16-3.19) with omega_i = 2 pi nu, the biases of
/// the [`Command`] (varphi_ij = desired phi_j - phi_i) and uniform couplings.
/// Stepped with classical RK4; the coupling sum is evaluated in O(N) with
/// sin(e_j - e_i) = sin e_j cos e_i - cos e_j sin e_i.
#[derive(Debug, Clone)]
pub struct IjspeertCpg<T, const N: usize> {
    command: Command<T, N>,
    params: IjspeertParams<T>,
    state: CpgState<T, N>,
    last_correction: [T; N],
    time: T,
}

impl<T: Real, const N: usize> IjspeertCpg<T, N> {
    /// A CPG in the zero state with the thesis's constants. N >= 2 at
    /// compile time:
    ///
    /// ```compile_fail,E0080
    /// use shoal_cpg::{Command, IjspeertCpg};
    /// let none: Option<Command<f32, 1>> = None;
    /// let _ = none.map(IjspeertCpg::new);
    /// ```
    pub fn new(command: Command<T, N>) -> Result<Self> {
        assert_joints!(N);
        Self::with_params(command, IjspeertParams::default())
    }

    /// A CPG in the zero state with the given constants (validated). N >= 2
    /// at compile time.
    pub fn with_params(command: Command<T, N>, params: IjspeertParams<T>) -> Result<Self> {
        assert_joints!(N);
        params.validate()?;
        let mut cpg = Self {
            command,
            params,
            state: CpgState::zero(),
            last_correction: [T::zero(); N],
            time: T::zero(),
        };
        cpg.state.dphi = cpg.phase_rate(&cpg.state.phi, &cpg.state.r, &cpg.last_correction);
        Ok(cpg)
    }

    /// The model constants.
    pub fn params(&self) -> &IjspeertParams<T> {
        &self.params
    }

    /// Eq. (3.16): the phase velocities for phases `phi`, amplitudes `r`.
    fn phase_rate(&self, phi: &[T; N], r: &[T; N], correction: &[T; N]) -> [T; N] {
        let psi = self.command.pattern();
        let mut sc = [(T::zero(), T::zero()); N];
        let (mut rs, mut rc) = (T::zero(), T::zero());
        for i in 0..N {
            let (s, c) = (phi[i] - psi[i]).sin_cos_fast();
            sc[i] = (s, c);
            rs = rs + r[i] * s;
            rc = rc + r[i] * c;
        }
        let omega = self.command.omega();
        let mut out = [T::zero(); N];
        for i in 0..N {
            let (s, c) = sc[i];
            // sum_j w r_j sin(e_j - e_i) = w (cos e_i sum r_j sin e_j -
            // sin e_i sum r_j cos e_j); the j = i term cancels (to rounding).
            out[i] = omega + correction[i] + self.params.w * (c * rs - s * rc);
        }
        out
    }

    fn derivative(&self, s: &CpgState<T, N>, correction: &[T; N]) -> CpgState<T, N> {
        let (ar, ax) = (self.params.a_r, self.params.a_x);
        let quarter = T::of(0.25);
        let mut d = CpgState::zero();
        d.phi = self.phase_rate(&s.phi, &s.r, correction);
        for i in 0..N {
            d.r[i] = s.dr[i];
            d.dr[i] = ar * (ar * quarter * (self.command.amplitudes()[i] - s.r[i]) - s.dr[i]);
            d.x[i] = s.dx[i];
            d.dx[i] = ax * (ax * quarter * (self.command.offsets()[i] - s.x[i]) - s.dx[i]);
        }
        d
    }

    /// One RK4 step of eqs. (3.16)-(3.18).
    pub fn step_rk4(&mut self, dt: T, correction: &[T; N]) -> Result<()> {
        let dt = check_dt(dt)?;
        check_correction(correction)?;
        let s0 = self.state;
        let half = dt / T::of(2.0);
        let k1 = self.derivative(&s0, correction);
        let k2 = self.derivative(&axpy(&s0, half, &k1), correction);
        let k3 = self.derivative(&axpy(&s0, half, &k2), correction);
        let k4 = self.derivative(&axpy(&s0, dt, &k3), correction);
        let mut s = rk4_combine(&s0, dt, &k1, &k2, &k3, &k4);
        // phi is first order: dphi is the right-hand side, not a state.
        s.dphi = self.phase_rate(&s.phi, &s.r, correction);
        self.state = s;
        self.last_correction = *correction;
        self.time = self.time + dt;
        Ok(())
    }
}

impl<T: Real, const N: usize> Cpg<T, N> for IjspeertCpg<T, N> {
    fn set_command(&mut self, command: Command<T, N>) -> Result<()> {
        self.command = command;
        self.state.dphi = self.phase_rate(&self.state.phi, &self.state.r, &self.last_correction);
        Ok(())
    }

    fn command(&self) -> &Command<T, N> {
        &self.command
    }

    fn step_corrected(&mut self, dt: T, correction: &[T; N]) -> Result<()> {
        self.step_rk4(dt, correction)
    }

    fn state(&self) -> CpgState<T, N> {
        self.state
    }

    /// Replaces the state; `dphi` is ignored (recomputed from eq. 3.16).
    fn set_state(&mut self, state: CpgState<T, N>) -> Result<()> {
        state.validate()?;
        self.state = state;
        self.state.dphi = self.phase_rate(&state.phi, &state.r, &self.last_correction);
        Ok(())
    }

    fn time(&self) -> T {
        self.time
    }
}
