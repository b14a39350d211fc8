//! Scenario files (TOML): which experiment, its commands and parameters.
//! Unknown keys and bad values are errors naming the file and line.

use serde::{Deserialize, Serialize};

use crate::agents::tank::ShoalScenario;
use crate::board::{BoardParams, RadioParams, SimTable, radio_seed, whole_us};
use crate::camera::CameraParams;
use crate::energy::EnergyParams;
use crate::error::SimError;
use crate::formation_config::FormationScenario;
use crate::formation_energy::FormationEnergyScenario;
use crate::params::{FishParams, WakeParams, non_negative, positive};
use crate::phase_matching::PhaseMatchingScenario;
use crate::world::{ObstacleParams, TankParams};

/// Longest simulated run, s (ten hours): scenarios and measurements above
/// it are rejected before they start.
pub const MAX_DURATION: f64 = 36_000.0;

/// A scenario file's defaults: seed 1, physics step 1 ms, 20 s, a log row
/// every 40 ms.
pub const DEFAULT_SEED: u64 = 1;
/// See [`DEFAULT_SEED`].
pub const DEFAULT_DT: f64 = 1e-3;
/// See [`DEFAULT_SEED`].
pub const DEFAULT_DURATION: f64 = 20.0;
/// See [`DEFAULT_SEED`].
pub const DEFAULT_LOG_PERIOD: f64 = 0.04;
/// The physics step of the obstacle scenarios (`shoal sim obstacle`,
/// `shoal.sim.obstacle`, `shoal sim serve`), s: the 2 ms at which Table
/// 6.1's friction was fitted (docs/sim-calibration.md).
pub const OBSTACLE_DT: f64 = 2e-3;

/// The constant command of a single-fish run (`Scenario::single`): CPG
/// frequency nu (Hz), offset X (rad, eq. 3.8) and duration (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleRun {
    /// Frequency nu, Hz.
    pub freq: f64,
    /// Offset X, rad (> 0 turns right).
    pub offset: f64,
    /// Duration, s.
    pub duration: f64,
}

/// `shoal sim swim`'s and `shoal.sim.swim`'s defaults: straight ahead at
/// 2.5 Hz (the fastest gait of Table 3.1's sweep) for a scenario's 20 s.
pub const SWIM_DEFAULTS: SingleRun = SingleRun {
    freq: 2.5,
    offset: 0.0,
    duration: DEFAULT_DURATION,
};
/// `shoal sim turn`'s and `shoal.sim.turn`'s defaults: the turn of Fig. 3.7
/// (1 Hz, X = 1 rad) for 30 s, several full circles.
pub const TURN_DEFAULTS: SingleRun = SingleRun {
    freq: 1.0,
    offset: 1.0,
    duration: 30.0,
};

/// The experiment a scenario runs (section 3.3, chapter 4, chapter 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// One fish swimming forward under (nu, X) commands (Fig. 3.2b).
    Swim,
    /// One fish turning (Fig. 3.7a/b): reports the radius.
    Turn,
    /// N fish removing the obstacle, 100 tasks (chapter 6).
    Obstacle,
    /// A diamond formation swimming forward with CPGs coupled by the
    /// antiphase law through the simulated radio (section 4.3).
    Formation,
    /// The vortex-phase-matching sweep (issue 18; Li et al., Nat. Commun.
    /// 11, 5408, 2020): a towed leader and follower in line, the follower's
    /// power over its distance and phase lag ([`crate::phase_matching`]).
    #[serde(rename = "phase_matching")]
    PhaseMatching,
    /// Fish agents (Couzin et al. 2002/2005) and robots led by the go-to
    /// controller in the tank (thesis section 7.2; `[shoal]`,
    /// [`crate::agents::tank`]).
    Shoal,
    /// The energy comparison of formations (issue 18, part 5): the cost of
    /// transport of a solo fish, a pair and a diamond held in a flume with
    /// the wake on, under each formation controller, over seeds
    /// ([`crate::formation_energy`]).
    #[serde(rename = "formation_energy")]
    FormationEnergy,
}

impl Kind {
    /// The name of the kind in a scenario file and in the summary.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Swim => "swim",
            Kind::Turn => "turn",
            Kind::Obstacle => "obstacle",
            Kind::Formation => "formation",
            Kind::PhaseMatching => "phase_matching",
            Kind::Shoal => "shoal",
            Kind::FormationEnergy => "formation_energy",
        }
    }
}

/// A command step: from time `t` on, frequency `freq` and offset `offset`
/// (the behaviour sequence of Fig. 3.5 is four of these).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandStep {
    /// Start time, s.
    pub t: f64,
    /// Frequency nu, Hz (0 stops the fish).
    pub freq: f64,
    /// Offset X, rad (> 0 turns right).
    pub offset: f64,
}

/// The obstacle experiment (sections 6.1-6.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleScenario {
    /// Obstacle 1, 2 or 3 (1.6, 2.0, 2.5 kg).
    pub number: u8,
    /// Group size N.
    pub fish: usize,
    /// Tasks in the evolution (100 in the experiments).
    pub tasks: usize,
    /// Time limit of one task, s (30 s).
    pub time_limit: f64,
    /// Strategy update rate lambda (0.9 in the experiments).
    pub lambda: f64,
    /// Initial personality of every fish (0.5).
    pub initial_personality: f64,
    /// Frequency the C-players swim and push at, Hz.
    pub push_freq: f64,
    /// Seconds per unit of the decision time t_D ~ Exp(mean 1/s_i) of
    /// section 6.2.1. Default 0.04 s, one camera frame of the host's
    /// decision loop (section 2.2); see docs/sim-calibration.md.
    pub decision_time_unit: f64,
    /// If set, every task has exactly this many pushers from t = 0 and no
    /// game (the measurement of Table 6.1).
    pub fixed_pushers: Option<usize>,
    /// Overrides of the obstacle's physical parameters.
    pub body: Option<ObstacleParams>,
    /// Fish agents in the group (`[obstacle.agents]`; issue 19, part 4):
    /// real fish drawn to the feeding area, not players of the game.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agents: Option<crate::agents::tank::ObstacleAgents>,
}

impl Default for ObstacleScenario {
    fn default() -> Self {
        Self {
            number: 1,
            fish: 5,
            tasks: 100,
            time_limit: 30.0,
            lambda: 0.9,
            initial_personality: 0.5,
            push_freq: 2.5,
            decision_time_unit: 0.04,
            fixed_pushers: None,
            body: None,
            agents: None,
        }
    }
}

impl ObstacleScenario {
    /// The obstacle's physical parameters.
    pub fn obstacle_params(&self) -> ObstacleParams {
        self.body
            .clone()
            .unwrap_or_else(|| ObstacleParams::number(self.number))
    }
}

/// Where outputs go (the CLI's flags override these).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// MCAP log path.
    pub mcap: Option<String>,
    /// PNG render path.
    pub png: Option<String>,
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Which experiment.
    pub kind: Kind,
    /// Master seed of all random streams.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Physics step, s (1 ms default, see docs/sim2d.md).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Duration (swim, turn), s.
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Logging period of poses and joints, s.
    #[serde(default = "default_log_period")]
    pub log_period: f64,
    /// Speed table (TOML or JSON, the format `shoal tune` writes) that every
    /// fish's transition layer loads; a relative path is relative to the
    /// scenario file (resolved when the file is parsed). Absent: the shipped
    /// simulator-tuned table (`board::default_speed_table`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_table: Option<String>,
    /// The tank; swim and turn run in open water when absent.
    #[serde(default)]
    pub tank: Option<TankParams>,
    /// The camera.
    #[serde(default)]
    pub camera: CameraParams,
    /// Robot parameters.
    #[serde(default)]
    pub fish: FishParams,
    /// The fish's on-board controller (shoal-fish): control period.
    #[serde(default, skip_serializing_if = "is_default_board")]
    pub board: BoardParams,
    /// The command radio between the host and the fish (default 115200
    /// baud, no latency, no loss). Not for `kind = "formation"`, whose radio
    /// is set in `[formation]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radio: Option<RadioParams>,
    /// Commands for swim / turn (at least one).
    #[serde(default)]
    pub command: Vec<CommandStep>,
    /// The obstacle experiment.
    #[serde(default)]
    pub obstacle: Option<ObstacleScenario>,
    /// The formation experiment (defaults when absent).
    #[serde(default)]
    pub formation: Option<FormationScenario>,
    /// The wake (docs/wake.md): absent, no wake (every calibrated result
    /// as it was); `[wake]` switches it on with these parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wake: Option<WakeParams>,
    /// The energy record (servo power, cost of transport) of a swim, turn
    /// or formation run: absent, none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyParams>,
    /// The phase-matching sweep (`kind = "phase_matching"`; defaults when
    /// absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase_matching: Option<PhaseMatchingScenario>,
    /// The mixed shoal of fish agents and robots (`kind = "shoal"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shoal: Option<ShoalScenario>,
    /// The formation energy comparison (`kind = "formation_energy"`;
    /// defaults when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub formation_energy: Option<FormationEnergyScenario>,
    /// The on-board heading hold (`kind = "swim"` only; absent: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<crate::heading::HeadingParams>,
    /// Output paths.
    #[serde(default)]
    pub output: OutputConfig,
}

fn is_default_board(b: &BoardParams) -> bool {
    *b == BoardParams::default()
}

fn default_seed() -> u64 {
    DEFAULT_SEED
}
fn default_dt() -> f64 {
    DEFAULT_DT
}
fn default_duration() -> f64 {
    DEFAULT_DURATION
}
fn default_log_period() -> f64 {
    DEFAULT_LOG_PERIOD
}

impl Scenario {
    /// A swim or turn scenario with one constant command.
    pub fn single(kind: Kind, freq: f64, offset: f64, duration: f64) -> Self {
        Self {
            kind,
            seed: 1,
            dt: default_dt(),
            duration,
            log_period: default_log_period(),
            speed_table: None,
            tank: None,
            camera: CameraParams::default(),
            fish: FishParams::default(),
            board: BoardParams::default(),
            radio: None,
            command: vec![CommandStep {
                t: 0.0,
                freq,
                offset,
            }],
            obstacle: None,
            formation: None,
            wake: None,
            energy: None,
            phase_matching: None,
            shoal: None,
            formation_energy: None,
            heading: None,
            output: OutputConfig::default(),
        }
    }

    /// The phase-matching sweep (issue 18) with the default wake, 1 ms step,
    /// runs of `duration` s.
    pub fn phase_matching(cfg: PhaseMatchingScenario, duration: f64) -> Self {
        let mut s = Self::single(Kind::PhaseMatching, 0.0, 0.0, duration);
        s.command.clear();
        s.wake = Some(WakeParams::default());
        s.phase_matching = Some(cfg);
        s
    }

    /// The formation energy comparison (issue 18, part 5) with the default
    /// wake, 1 ms step, runs of `duration` s, master seed `seed`.
    pub fn formation_energy(cfg: FormationEnergyScenario, duration: f64, seed: u64) -> Self {
        let mut s = Self::single(Kind::FormationEnergy, 0.0, 0.0, duration);
        s.command.clear();
        s.seed = seed;
        s.wake = Some(WakeParams::default());
        s.formation_energy = Some(cfg);
        s
    }

    /// The formation scenario (section 4.3) in its default tank.
    pub fn formation(cfg: FormationScenario, duration: f64, seed: u64) -> Self {
        let mut s = Self::single(Kind::Formation, 0.0, 0.0, duration);
        s.command.clear();
        s.seed = seed;
        s.tank = Some(FormationScenario::default_tank());
        s.formation = Some(cfg);
        s
    }

    /// The mixed-shoal scenario (`kind = "shoal"`) in the default tank,
    /// physics step 2 ms.
    pub fn shoal(cfg: ShoalScenario, duration: f64, seed: u64) -> Self {
        let mut s = Self::single(Kind::Shoal, 0.0, 0.0, duration);
        s.command.clear();
        s.seed = seed;
        s.dt = OBSTACLE_DT;
        s.log_period = 0.2;
        s.tank = Some(TankParams::default());
        s.shoal = Some(cfg);
        s
    }

    /// The obstacle scenario with defaults.
    pub fn obstacle(cfg: ObstacleScenario, seed: u64) -> Self {
        let mut s = Self::single(Kind::Obstacle, 0.0, 0.0, 0.0);
        s.command.clear();
        s.seed = seed;
        s.log_period = 0.2;
        s.tank = Some(TankParams::default());
        s.obstacle = Some(cfg);
        s
    }

    /// Parses TOML text; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, SimError> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|sp| line_col(text, sp.start))
                .unwrap_or((0, 0));
            SimError::Scenario {
                file: file.to_string(),
                line,
                column,
                msg: e.message().to_string(),
            }
        })?;
        s.validate().map_err(|e| match e {
            SimError::Parameter { name, msg } => {
                let (line, column) = find_key(text, &name);
                SimError::Scenario {
                    file: file.to_string(),
                    line,
                    column,
                    msg: format!("invalid `{name}`: {msg}"),
                }
            }
            other => other,
        })?;
        if let Some(given) = s.speed_table.take() {
            let path = resolve_relative(file, &given);
            SimTable::load(&path).map_err(|e| {
                let (line, column) = find_key(text, "speed_table");
                SimError::Scenario {
                    file: file.to_string(),
                    line,
                    column,
                    msg: format!("invalid `speed_table` {given:?}: {e}"),
                }
            })?;
            s.speed_table = Some(path);
        }
        Ok(s)
    }

    /// The speed table the fish load: the file of `speed_table`, or the
    /// shipped simulator-tuned table.
    pub fn load_speed_table(&self) -> Result<SimTable, SimError> {
        match &self.speed_table {
            Some(p) => SimTable::load(p).map_err(|e| SimError::param("speed_table", e.to_string())),
            None => crate::board::default_speed_table(),
        }
    }

    /// The configuration of the command radio (`[radio]`, or its defaults),
    /// seeded from the master seed.
    pub fn command_radio(&self) -> Result<shoal_link::radio::RadioConfig, SimError> {
        let r = self.radio.clone().unwrap_or_default();
        r.validate()?;
        Ok(r.config(radio_seed(self.seed)))
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &str) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::io(path, e))?;
        Self::from_toml_str(&text, path)
    }

    /// The scenario as TOML.
    pub fn to_toml(&self) -> Result<String, SimError> {
        toml::to_string(self).map_err(|e| SimError::param("scenario", e))
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), SimError> {
        if !self.dt.is_finite() || !(1e-4..=5e-3).contains(&self.dt) {
            return Err(SimError::param("dt", "must be in [0.0001, 0.005] s"));
        }
        whole_us("dt", self.dt)?;
        self.board.validate(self.dt)?;
        if let Some(r) = &self.radio {
            if self.kind == Kind::Formation {
                return Err(SimError::param(
                    "radio",
                    "kind = \"formation\" sets its radio in [formation] (baud, delay, loss, bit_error_rate)",
                ));
            }
            r.validate()?;
        }
        non_negative("duration", self.duration)?;
        if self.duration > MAX_DURATION {
            return Err(SimError::param(
                "duration",
                format!("must be at most {MAX_DURATION} s"),
            ));
        }
        positive("log_period", self.log_period)?;
        if let Some(p) = &self.speed_table
            && p.trim().is_empty()
        {
            return Err(SimError::param("speed_table", "must be a file path"));
        }
        if let Some(t) = &self.tank {
            t.validate()?;
        }
        if let Some(w) = &self.wake {
            w.validate()?;
        }
        if let Some(e) = &self.energy {
            if !matches!(self.kind, Kind::Swim | Kind::Turn | Kind::Formation) {
                return Err(SimError::param(
                    "energy",
                    format!(
                        "[energy] is for kind = \"swim\", \"turn\" or \"formation\" (a phase-matching sweep always measures power; obstacle tasks teleport the fish), not {:?}",
                        self.kind.name()
                    ),
                ));
            }
            e.validate(self.duration)?;
        }
        if self.phase_matching.is_some() && self.kind != Kind::PhaseMatching {
            return Err(SimError::param(
                "phase_matching",
                "[phase_matching] is only for kind = \"phase_matching\"",
            ));
        }
        if let Some(h) = &self.heading {
            if self.kind != Kind::Swim {
                return Err(SimError::param(
                    "heading",
                    "[heading] is only for kind = \"swim\"",
                ));
            }
            let nu = self.command.last().map(|c| c.freq).unwrap_or(0.0);
            h.validate(nu, self.duration)?;
        }
        if self.formation_energy.is_some() && self.kind != Kind::FormationEnergy {
            return Err(SimError::param(
                "formation_energy",
                "[formation_energy] is only for kind = \"formation_energy\"",
            ));
        }
        self.camera.validate()?;
        self.fish.validate()?;
        if let Some(first) = self.command.first()
            && first.t != 0.0
        {
            return Err(SimError::param(
                "t",
                format!(
                    "the first [[command]] must start at t = 0 (to wait, give freq = 0 at t = 0), got {}",
                    first.t
                ),
            ));
        }
        let mut last = f64::NEG_INFINITY;
        for c in &self.command {
            non_negative("t", c.t)?;
            if c.t < last {
                return Err(SimError::param("t", "command times must not decrease"));
            }
            last = c.t;
            if !c.freq.is_finite() || !(c.freq == 0.0 || (0.5..=3.0).contains(&c.freq)) {
                return Err(SimError::param(
                    "freq",
                    format!("must be 0 or in [0.5, 3.0] Hz, got {}", c.freq),
                ));
            }
            if !c.offset.is_finite() || c.offset.abs() > 1.0 {
                return Err(SimError::param(
                    "offset",
                    format!("must be in [-1, 1] rad, got {}", c.offset),
                ));
            }
        }
        if self.shoal.is_some() && self.kind != Kind::Shoal {
            return Err(SimError::param("shoal", "[shoal] needs kind = \"shoal\""));
        }
        match self.kind {
            Kind::Shoal => {
                positive("duration", self.duration)?;
                let sh = self
                    .shoal
                    .as_ref()
                    .ok_or_else(|| SimError::param("shoal", "kind = \"shoal\" needs [shoal]"))?;
                if !self.command.is_empty() || self.obstacle.is_some() || self.formation.is_some() {
                    return Err(SimError::param(
                        "shoal",
                        "kind = \"shoal\" takes no [[command]], [obstacle] or [formation]",
                    ));
                }
                sh.validate(&self.tank.clone().unwrap_or_default(), self.dt)?;
            }
            Kind::Swim | Kind::Turn => {
                if self.command.is_empty() {
                    return Err(SimError::param("command", "needs at least one [[command]]"));
                }
                positive("duration", self.duration)?;
            }
            Kind::Obstacle => {
                let o = self.obstacle.as_ref().ok_or_else(|| {
                    SimError::param("obstacle", "kind = \"obstacle\" needs [obstacle]")
                })?;
                if !(1..=3).contains(&o.number) {
                    return Err(SimError::param("number", "obstacle must be 1, 2 or 3"));
                }
                if o.fish == 0 || o.fish > 14 {
                    return Err(SimError::param("fish", "must be in 1..=14"));
                }
                if o.tasks == 0 || o.tasks > 10_000 {
                    return Err(SimError::param("tasks", "must be in 1..=10000"));
                }
                positive("time_limit", o.time_limit)?;
                if !(o.lambda > 0.0 && o.lambda < 1.0) {
                    return Err(SimError::param("lambda", "must be in (0, 1)"));
                }
                if !(o.initial_personality > 0.0 && o.initial_personality <= 1.0) {
                    return Err(SimError::param("initial_personality", "must be in (0, 1]"));
                }
                if !(0.5..=3.0).contains(&o.push_freq) {
                    return Err(SimError::param("push_freq", "must be in [0.5, 3.0] Hz"));
                }
                if !(o.decision_time_unit.is_finite()
                    && o.decision_time_unit > 0.0
                    && o.decision_time_unit <= 10.0)
                {
                    return Err(SimError::param(
                        "decision_time_unit",
                        "must be in (0, 10] s",
                    ));
                }
                if let Some(k) = o.fixed_pushers
                    && k > o.fish
                {
                    return Err(SimError::param("fixed_pushers", "must be at most `fish`"));
                }
                if let Some(b) = &o.body {
                    b.validate()?;
                }
                if let Some(a) = &o.agents {
                    a.validate()?;
                }
            }
            Kind::Formation => {
                positive("duration", self.duration)?;
                if !self.command.is_empty() {
                    return Err(SimError::param(
                        "command",
                        "kind = \"formation\" takes no [[command]] (set [formation] freq)",
                    ));
                }
                let tank = self
                    .tank
                    .clone()
                    .unwrap_or_else(FormationScenario::default_tank);
                self.formation.clone().unwrap_or_default().validate(
                    self.duration,
                    self.dt,
                    &self.board,
                    self.camera.period,
                    &tank,
                )?;
            }
            Kind::PhaseMatching => self.validate_phase_matching()?,
            Kind::FormationEnergy => self.validate_formation_energy()?,
        }
        // The command radio carries the worst case: every fish commanded
        // every camera frame (SET_GAIT and ACK) and the heartbeats.
        let fish = match (self.kind, &self.obstacle) {
            (Kind::Obstacle, Some(o)) => o.fish,
            (Kind::Formation | Kind::PhaseMatching | Kind::FormationEnergy, _) => 0,
            (Kind::Shoal, _) => self.shoal.as_ref().map_or(0, |s| s.robot.len()),
            _ => 1,
        };
        if fish > 0 {
            let baud = self
                .radio
                .as_ref()
                .map_or(RadioParams::default().baud, |r| r.baud);
            let load = crate::fleet::worst_case_load(baud, fish, self.camera.period, 0.0)?;
            if load > 1.0 {
                return Err(SimError::param(
                    "radio.baud",
                    format!(
                        "{baud} baud cannot carry {fish} fish commanded every camera frame ({:.0} % of the channel)",
                        load * 100.0
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// The phase-matching sweep reads `dt`, `duration`, `speed_table`,
    /// `[fish]`, `[wake]` (required) and `[phase_matching]`; every table it
    /// would not read is an error, not ignored.
    fn validate_phase_matching(&self) -> Result<(), SimError> {
        let refuse = |name: &str, what: &str| {
            Err(SimError::param(
                name,
                format!("kind = \"phase_matching\" {what}"),
            ))
        };
        if self.wake.is_none() {
            return refuse(
                "wake",
                "needs a [wake] table (the wake is what it measures)",
            );
        }
        if !self.command.is_empty() {
            return refuse(
                "command",
                "takes no [[command]] (set [phase_matching] freq)",
            );
        }
        if self.tank.is_some() {
            return refuse("tank", "runs in open water (no [tank])");
        }
        if self.obstacle.is_some() || self.formation.is_some() {
            return refuse("obstacle", "takes no [obstacle] or [formation]");
        }
        if self.radio.is_some() || self.board != BoardParams::default() {
            return refuse(
                "radio",
                "drives the fish through their pilot API at the physics step (no [radio], no [board])",
            );
        }
        if self.camera != CameraParams::default() {
            return refuse("camera", "uses no camera (no [camera])");
        }
        if self.output.mcap.is_some() || self.output.png.is_some() {
            return refuse(
                "output",
                "is a sweep of many runs and writes no MCAP log or PNG (its result is the summary; --json for machines)",
            );
        }
        self.phase_matching
            .clone()
            .unwrap_or_default()
            .validate(self.duration)
    }
}

impl Scenario {
    /// The formation energy comparison reads `seed`, `dt`, `duration`,
    /// `speed_table`, `[fish]`, `[wake]` (required) and
    /// `[formation_energy]`; every table it would not read is an error, not
    /// ignored.
    fn validate_formation_energy(&self) -> Result<(), SimError> {
        let refuse = |name: &str, what: &str| {
            Err(SimError::param(
                name,
                format!("kind = \"formation_energy\" {what}"),
            ))
        };
        if self.wake.is_none() {
            return refuse(
                "wake",
                "needs a [wake] table (the wake is what saves the energy)",
            );
        }
        if !self.command.is_empty() {
            return refuse(
                "command",
                "takes no [[command]] (set [formation_energy] freq)",
            );
        }
        if self.tank.is_some() {
            return refuse(
                "tank",
                "holds the fish in a flume in open water (no [tank])",
            );
        }
        if self.obstacle.is_some() || self.formation.is_some() {
            return refuse("obstacle", "takes no [obstacle] or [formation]");
        }
        if self.radio.is_some() || self.board != BoardParams::default() {
            return refuse(
                "radio",
                "sets its radio in [formation_energy] (rate, baud, delay, bits, loss) and runs the boards at the physics step (no [radio], no [board])",
            );
        }
        if self.camera != CameraParams::default() {
            return refuse("camera", "uses no camera (no [camera])");
        }
        if self.output.mcap.is_some() || self.output.png.is_some() {
            return refuse(
                "output",
                "is a comparison of many runs and writes no MCAP log or PNG (its result is the summary; --json for machines)",
            );
        }
        self.formation_energy
            .clone()
            .unwrap_or_default()
            .validate(self.duration, self.dt)
    }
}

/// `path` relative to the directory of the scenario file `file` (unchanged
/// if absolute, or if `file` has no directory).
fn resolve_relative(file: &str, path: &str) -> String {
    let p = std::path::Path::new(path);
    if p.is_absolute() {
        return path.to_string();
    }
    match std::path::Path::new(file).parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(p).to_string_lossy().into_owned(),
        _ => path.to_string(),
    }
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

/// Line of the first `key =` (the last path segment of `name`).
fn find_key(text: &str, name: &str) -> (usize, usize) {
    let key = name.rsplit('.').next().unwrap_or(name);
    for (i, l) in text.lines().enumerate() {
        let t = l.trim_start();
        if let Some(rest) = t.strip_prefix(key)
            && rest.trim_start().starts_with('=')
        {
            return (i + 1, l.len() - t.len() + 1);
        }
        if t.starts_with('[') && t.trim_matches(|c| c == '[' || c == ']') == key {
            return (i + 1, 1);
        }
    }
    (0, 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_key_names_line() {
        let text = "kind = \"swim\"\nduration = 5.0\nspeeed = 3\n";
        let e = Scenario::from_toml_str(text, "x.toml").unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("x.toml:3:"), "{s}");
        assert!(s.contains("speeed"), "{s}");
    }

    #[test]
    fn bad_value_names_line() {
        let text = "kind = \"swim\"\n\n[[command]]\nt = 0.0\nfreq = 7.0\noffset = 0.0\n";
        let e = Scenario::from_toml_str(text, "y.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("y.toml:5:"), "{e}");
        let text = "kind = \"swim\"\ndt = nan\n[[command]]\nt = 0.0\nfreq = 1.0\noffset = 0.0\n";
        let e = Scenario::from_toml_str(text, "z.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("z.toml:2:"), "{e}");
    }

    #[test]
    fn round_trip() {
        let s = Scenario::single(Kind::Turn, 1.0, -0.5, 30.0);
        let t = s.to_toml().unwrap();
        assert_eq!(Scenario::from_toml_str(&t, "t").unwrap(), s);
    }
}
