//! The one runner against the plain sequential schedule: the in-process pipeline (three
//! runners wired as the processes are) gives, bit for bit, what handing every input to the
//! three stages at once in event-time order gives — the schedule the service is specified by
//! (outputs reach the strapdown at their time plus D; a row takes the mode the supervisor
//! holds at its time).

mod common;

use std::collections::VecDeque;
use strapnav_earth::magnetic::CivilDate;
use strapnav_nav::ekf::Ekf;
use strapnav_nav::messages::{InsState, Mode, ModeChange};
use strapnav_nav::pipeline::{Input, PipelineStats, Solution, is_published, solution_for};
use strapnav_nav::strapdown::Strapdown;
use strapnav_nav::supervisor::Supervisor;
use strapnav_nav::{ConfigError, FilterKind, ImuSample, InputError, NavConfig};
use strapnav_sim::Scenario;

/// The schedule as it was written before the runner: one input at a time through all three.
struct Sequential {
    strapdown: Strapdown,
    ekf: Ekf,
    supervisor: Supervisor,
    decimation: u32,
    epoch: u64,
    last_t: [Option<i64>; 4],
    /// rows waiting for the supervisor to pass their time
    pending: VecDeque<Solution>,
    ready: Vec<Solution>,
    modes: Vec<ModeChange>,
    last_state: Option<InsState>,
    stats: PipelineStats,
}

impl Sequential {
    /// `date`: the day of the data (magnetic model).
    fn new(cfg: &NavConfig, date: CivilDate) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            strapdown: Strapdown::new(cfg, date),
            ekf: Ekf::new(cfg, date),
            supervisor: Supervisor::new(cfg),
            decimation: cfg.output.decimation,
            epoch: 0,
            last_t: [None; 4],
            pending: VecDeque::new(),
            ready: Vec::new(),
            modes: Vec::new(),
            last_state: None,
            stats: PipelineStats::default(),
        })
    }

    fn refuse(&mut self, sensor: usize, e: InputError) {
        self.stats.refused[sensor] += 1;
        if self.stats.refusals.len() < 100 {
            self.stats.refusals.push(e);
        }
    }

    /// Take one input. Inputs out of time order on their own stream, or invalid, are refused
    /// (counted, reported) and change nothing.
    fn push(&mut self, input: &Input) {
        let t = input.t_ns();
        let k = input.stream();
        if let Some(prev) = self.last_t[k]
            && t <= prev
        {
            let sensor = ["imu", "gps", "baro", "mag"][k];
            self.refuse(k, InputError::TimeNotIncreasing { sensor, t_ns: t, previous_ns: prev });
            return;
        }
        // every input before t is in: rows before t get their mode
        self.release_before(t);
        let result = match input {
            Input::Imu(s) => self.on_imu(s),
            Input::Gps(f) => {
                self.supervisor.on_gps(f);
                self.strapdown.on_gps(f).and_then(|_| self.ekf.on_gps(f))
            }
            Input::Baro(b) => self.strapdown.on_baro(b).and_then(|_| self.ekf.on_baro(b)),
            Input::Mag(m) => self.strapdown.on_mag(m).and_then(|_| self.ekf.on_mag(m)),
        };
        match result {
            Ok(()) => self.last_t[k] = Some(t),
            Err(e) => self.refuse(k, e),
        }
        self.route();
    }

    fn on_imu(&mut self, s: &ImuSample) -> Result<(), InputError> {
        let state = self.strapdown.on_imu(s)?;
        self.epoch += 1;
        if is_published(self.epoch, self.decimation)
            && let Some(row) = solution_for(&self.strapdown, &state)
        {
            self.pending.push_back(row);
        }
        self.ekf.on_ins(&state);
        self.supervisor.on_ins(&state);
        self.last_state = Some(state);
        Ok(())
    }

    /// Filter outputs to the strapdown (applied after D) and the supervisor; mode changes logged.
    fn route(&mut self) {
        for o in self.ekf.take_outputs() {
            self.strapdown.on_ekf(&o);
            self.supervisor.on_ekf(&o);
        }
        self.modes.extend(self.supervisor.take_changes());
    }

    /// Mode at time `t` (the last change at or before it).
    fn mode_at(&self, t_ns: i64) -> Mode {
        let i = self.modes.partition_point(|c| c.t_ns <= t_ns);
        match i {
            0 => Mode::Startup,
            i => self.modes[i - 1].mode,
        }
    }

    fn release_before(&mut self, t_ns: i64) {
        while self.pending.front().is_some_and(|r| r.t_ns < t_ns) {
            if let Some(mut r) = self.pending.pop_front() {
                r.mode = self.mode_at(r.t_ns);
                self.ready.push(r);
            }
        }
    }

    /// Solutions whose mode is settled, in time order.
    fn take_solutions(&mut self) -> Vec<Solution> {
        self.stats.solutions += self.ready.len() as u64;
        std::mem::take(&mut self.ready)
    }

    /// End of input: settle the remaining rows and return the counters.
    fn finish(&mut self) -> Vec<Solution> {
        self.release_before(i64::MAX);
        self.take_solutions()
    }

    fn modes(&self) -> Vec<ModeChange> {
        self.modes.clone()
    }
    fn refused(&self) -> [u64; 4] {
        self.stats.refused
    }
}

fn sequential(inputs: &[Input], cfg: &NavConfig, date: CivilDate) -> (Vec<Solution>, Vec<ModeChange>, [u64; 4]) {
    let mut p = Sequential::new(cfg, date).unwrap();
    let mut out = Vec::new();
    for i in inputs {
        p.push(i);
        out.extend(p.take_solutions());
    }
    out.extend(p.finish());
    (out, p.modes(), p.refused())
}

fn assert_same(inputs: &[Input], cfg: &NavConfig, date: CivilDate) -> PipelineStats {
    let (expected, modes, refused) = sequential(inputs, cfg, date);
    let (got, stats) = common::solve_inputs(inputs, cfg, date);
    assert_eq!(got.len(), expected.len(), "as many rows");
    for (g, e) in got.iter().zip(&expected) {
        assert_eq!(g, e, "row at t = {} s", e.t_ns as f64 / 1e9);
    }
    assert_eq!(stats.mode_changes, modes, "the same mode changes");
    assert_eq!(stats.refused, refused, "the same refusals");
    assert!(modes.iter().any(|c| c.mode == Mode::Nav) && modes.iter().any(|c| c.mode == Mode::Outage), "{modes:?}");
    stats
}

#[test]
fn the_runners_compute_the_sequential_schedule_bit_for_bit_through_alignment_outages_and_bad_input() {
    let s = Scenario::paper();
    let run = common::simulate(&s, 7);
    let date = s.scenario.date;
    let mut cfg = NavConfig::default();
    // bad input on the way: a non-finite IMU sample, a GPS fix repeating its time
    let mut inputs = run.inputs.clone();
    let i = inputs.iter().position(|x| matches!(x, Input::Imu(_)) && x.t_ns() > 400_000_000_000).unwrap();
    if let Input::Imu(ImuSample { t_ns, .. }) = inputs[i] {
        inputs.insert(
            i + 1,
            Input::Imu(ImuSample {
                t_ns: t_ns + 1,
                gyro_rad_s: nalgebra::Vector3::repeat(f64::NAN),
                accel_m_s2: nalgebra::Vector3::zeros(),
            }),
        );
    }
    let j = inputs.iter().position(|x| matches!(x, Input::Gps(_)) && x.t_ns() > 500_000_000_000).unwrap();
    inputs.insert(j + 1, inputs[j]);
    let stats = assert_same(&inputs, &cfg, date);
    assert_eq!(stats.refused[0], 1, "{:?}", stats.refusals);
    assert_eq!(stats.refused[1], 1, "{:?}", stats.refusals);
    assert!(matches!(stats.refusals.first(), Some(InputError::NonFinite { .. })), "{:?}", stats.refusals);

    // the paper's filter, every third row published, a longer correction delay
    cfg.filter = FilterKind::Paper;
    cfg.output.decimation = 3;
    cfg.ekf.correction_delay_s = 0.5;
    assert_same(&run.inputs, &cfg, date);
}

#[test]
fn an_input_older_than_another_streams_latest_is_refused_by_name_not_dropped_silently() {
    let s = Scenario::paper();
    let run = common::simulate(&s, 3);
    // a barometer reading held back behind the next IMU sample
    let mut inputs: Vec<Input> = run.inputs.iter().take(20_000).copied().collect();
    let b = inputs.iter().position(|x| matches!(x, Input::Baro(_)) && x.t_ns() > 10_000_000_000).unwrap();
    let late = inputs.remove(b);
    let i = b + inputs[b..].iter().position(|x| matches!(x, Input::Imu(_)) && x.t_ns() > late.t_ns()).unwrap();
    inputs.insert(i + 1, late);
    let (_, stats) = common::solve_inputs(&inputs, &NavConfig::default(), s.scenario.date);
    assert_eq!(stats.refused, [0, 0, 1, 0]);
    assert!(matches!(stats.refusals[..], [InputError::OutOfOrder { sensor: "baro", .. }]), "{:?}", stats.refusals);
    assert!(stats.refusals[0].to_string().contains("event-time order"), "{}", stats.refusals[0]);
}
