//! Table 1 of the 1975 report (appendix A, "Error analysis of sensor position locater"):
//! every run, under its four conditions, with the 1975 locator and the modern one beside
//! the printed values, the honest score of the reconstruction, and the data of Figures
//! 16-22.
//!
//! - [`printed`]: the table as printed ([`TABLE1`]), the signs we read, the values we doubt.
//! - [`run_table1`] (here): simulates every run and cell from `examples/table1.toml` (one
//!   target) and `examples/table1-two-targets.toml` (two), whose comments give each choice
//!   with the text behind it. Runs without noise were single deterministic runs in 1975 and
//!   are run once, the bins runs (48-52, 57-58) with the clock at t = 0 as SIMULATE starts
//!   it; runs with noise or coarse bins are also Monte Carlo trials, each with its own
//!   ChaCha8 stream keyed by run, condition and trial, so no number depends on the thread
//!   count.
//! - [`score`](mod@score): which cells are informative, the rule, the counts.
//! - [`stats`]: means, spreads, the paired tests of ml against classic, Holm.
//! - [`notes`]: what the notes say, with the numbers behind them.
//! - [`render`]: Markdown, CSV, the figure data.

pub mod notes;
pub mod printed;
pub mod render;
pub mod score;
pub mod stats;

pub use notes::Note;
pub use printed::{
    BiasCondition, CONDITIONS, Condition, DISTANCES, DOUBTS, Doubt, ErrorType, FINE_BINS, TABLE1,
    Table1Row, doubt,
};
pub use render::{CHOICES, FIGURES, figure_csv, summary, to_csv, to_markdown};
pub use score::{
    Class, Construction, ConstructionTally, RoundOrCut, Score, TOLERANCES, Tally, class,
    cut_agrees, half_unit, score, within,
};
pub use stats::{MIN_PAIRS, PairedTest, Stat, TEST_LEVEL, Verdict, normal_cdf, paired_test};

use crate::error::SimError;
use crate::scenario::{BiasSpec, Scenario};
use crate::simulate::{Simulation, simulate};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rayon::prelude::*;
use senloc_core::classic::{ClassicOptions, locate_classic};
use senloc_core::ml::{MlOptions, NoiseModel, Warning, locate_ml};
use thiserror::Error;

/// The one-target field of Table 1 (`examples/table1.toml`).
pub const ONE_TARGET_TOML: &str = include_str!("../../../../examples/table1.toml");
/// The two-target field of Table 1 (`examples/table1-two-targets.toml`).
pub const TWO_TARGETS_TOML: &str = include_str!("../../../../examples/table1-two-targets.toml");

/// Most trials per Monte Carlo cell: 100,000 already means six million simulations (about
/// half an hour on two cores), and the trial number must fit the stream key's 32 bits.
pub const MAX_TRIALS: usize = 100_000;

/// The passes shown where SPL's iteration does not settle: NPASS = 1 ..= this.
pub const NPASS_SHOWN: usize = 10;

/// A deterministic cell whose position still moves by more than this between its last two
/// passes (m), and by more than [`UNSETTLED_FRACTION`] of its radial error, has not settled.
pub const UNSETTLED_M: f64 = 1.0;

/// See [`UNSETTLED_M`].
pub const UNSETTLED_FRACTION: f64 = 0.01;

/// The single deterministic run of a cell (the clock at t = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Single {
    /// Classic's radial error (m); `None` where it gave no answer.
    pub classic: Option<f64>,
    /// How far classic's position moved in its last pass (m): how far from settled.
    pub classic_last_step: f64,
    /// ml's radial error, as `senloc locate` runs it (a given bias tested).
    pub ml: Option<f64>,
    /// Whether ml overruled the given bias (bias-set cells).
    pub ml_overruled: bool,
    /// ml with the given bias taken as exact (`--trust-bias`); bias-set cells only.
    pub ml_trust: Option<f64>,
}

/// One cell: printed, classic, ml, and how they compare.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub printed: Option<f64>,
    /// The printed text ("-", "4.0", "239"), whose last digit the score goes by.
    pub printed_text: &'static str,
    /// Where we doubt the printed value (shown beside it, never corrected).
    pub doubt: Option<&'static Doubt>,
    /// Classic over the Monte Carlo trials, or its single run where there are none.
    pub classic: Stat,
    /// ml over the same trials, as `senloc locate` runs it: with the bias set, the given
    /// bias is tested against the bearings and overruled where they contradict it.
    pub ml: Stat,
    /// Trials (of `classic.ok + classic.failed`) where ml overruled the given bias; such a
    /// trial is no bias-set result.
    pub ml_overruled: usize,
    /// ml taking the given bias as exact (`--trust-bias`): the bias-set comparison. Bias-set
    /// cells only.
    pub ml_trust: Option<Stat>,
    /// `ml.mean / classic.mean`, where classic's mean error is at least 1 cm.
    pub ratio: Option<f64>,
    /// `ml_trust.mean / classic.mean`, likewise.
    pub ratio_trust: Option<f64>,
    /// Monte Carlo runs only: ml against classic.
    pub test: Option<PairedTest>,
    /// Monte Carlo bias-set cells only: ml with `--trust-bias` against classic.
    pub test_trust: Option<PairedTest>,
    /// Monte Carlo runs only: the fraction of classic trials whose error is below the
    /// printed single draw (ties count half), where one is printed.
    pub printed_percentile: Option<f64>,
    /// The single deterministic run, where the run has no noise.
    pub single: Option<Single>,
    pub class: Class,
    /// Scored cells: the index into [`TOLERANCES`] of the smallest tolerance at which the
    /// single run agrees with the printed value; `None` where it agrees at none.
    pub within: Option<usize>,
    /// Scored cells: whether the single run agrees to the printed digit. Cells that hold by
    /// construction: whether ours holds. Single draws: `None`.
    pub agrees: Option<bool>,
    /// A deterministic cell whose iteration has not settled (see [`UNSETTLED_M`]): the
    /// radial error after NPASS = 1 ..= [`NPASS_SHOWN`] passes (`None` where SPL gave no
    /// answer, or cannot run that few passes).
    pub unsettled: Option<Vec<Option<f64>>>,
    /// A one-target informative cell off the printed digit that no other note explains:
    /// the radial error after NPASS = 1 ..= [`NPASS_SHOWN`] passes, as for `unsettled`.
    pub npass: Option<Vec<Option<f64>>>,
    pub notes: Vec<Note>,
}

impl Cell {
    /// The value the score holds against the printed one: the single run's classic.
    pub fn scored_value(&self) -> Option<f64> {
        self.single.and_then(|s| s.classic)
    }
}

/// One run of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct RowResult {
    pub row: Table1Row,
    /// Trials behind each cell's statistics: 1 for runs without Monte Carlo.
    pub trials: usize,
    pub cells: Vec<Cell>,
}

/// The whole table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1Result {
    /// Trials of each Monte Carlo cell.
    pub trials: usize,
    pub seed: u64,
    pub rows: Vec<RowResult>,
}

/// Why Table 1 cannot be run.
#[derive(Debug, Error)]
pub enum Table1Error {
    #[error("the Monte Carlo runs need at least 1 trial, not {0}")]
    NoTrials(usize),
    #[error("at most {MAX_TRIALS} trials per cell, not {0}")]
    TooManyTrials(usize),
    #[error("Table 1 has no run {0} (runs are 1-58)")]
    UnknownRun(u32),
    #[error("run {run} ({condition}): {error}")]
    Sim {
        run: u32,
        condition: String,
        error: SimError,
    },
}

/// How many trials [`run_table1`] simulates (each ticks once): the progress bar's length.
/// A run without noise has its single run, a Monte Carlo run `trials`, a bins run both.
pub fn total_trials(trials: usize) -> u64 {
    TABLE1
        .iter()
        .map(|r| {
            u64::from(r.is_deterministic()).saturating_add(if r.is_monte_carlo() {
                trials as u64
            } else {
                0
            })
        })
        // Saturating: a count beyond MAX_TRIALS is refused by the run, not by an overflow.
        .fold(0u64, u64::saturating_add)
        .saturating_mul(CONDITIONS.len() as u64)
}

/// The scenario of `row` under `cond`, before any trial's clock phase.
pub fn scenario(row: &Table1Row, cond: Condition) -> Result<Scenario, SimError> {
    let text = if cond.targets == 1 {
        ONE_TARGET_TOML
    } else {
        TWO_TARGETS_TOML
    };
    let mut s = Scenario::from_toml_str(text)?;
    let a = row.amount;
    s.field.bins = row.bins;
    s.locate.bias = match cond.bias {
        BiasCondition::Calculated => BiasSpec::Estimate,
        BiasCondition::Set => {
            BiasSpec::OffsetDeg(if row.error == ErrorType::Bias { a } else { 0.0 })
        }
    };
    match row.error {
        // Listing line 37: IF (KFLAG .EQ. 0) XMEAN = BIAS.
        ErrorType::Bias if cond.bias == BiasCondition::Calculated => s.noise.mean_deg = a,
        ErrorType::Noise => s.noise.k = a,
        ErrorType::Course => s.input_error.course_deg = a,
        ErrorType::X => s.input_error.x = a,
        ErrorType::Y => s.input_error.y = a,
        ErrorType::Z => s.input_error.z = a,
        ErrorType::Speed => s.input_error.speed = a,
        ErrorType::Temperature => s.input_error.temperature_c = a,
        _ => {}
    }
    s.validate()?;
    Ok(s)
}

/// The random stream of one trial: run, condition and trial each get their own bits.
fn stream(run: u32, cond: usize, trial: usize) -> u64 {
    (u64::from(run) << 40) | ((cond as u64) << 32) | trial as u64
}

/// The key of a row's single deterministic run: above every Monte Carlo trial number.
const SINGLE_TRIAL: usize = u32::MAX as usize;

/// One sensor's outcome in one trial.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct SensorTrial {
    classic: Option<f64>,
    classic_last_step: f64,
    ml: Option<f64>,
    ml_overruled: bool,
    ml_trust: Option<f64>,
}

type TrialErrors = [SensorTrial; 3];

/// ml's options for a sensor of `sim` (its bins and noise model told, as a user of such
/// sensors would tell `senloc locate`).
fn ml_options(sim: &Simulation, sc: &Scenario, truth_bias: f64) -> MlOptions {
    MlOptions {
        bias: sim.locator.bias_for(truth_bias),
        bin_width: Some(std::f64::consts::TAU / sc.field.bins as f64),
        sound_speed: sim.locator.sound_speed,
        // The simulated noise is the listing's sigma = XK sqrt(D + 1) (SENCHK): ml is told
        // that model; bins alone are constant.
        noise: if sc.noise.k > 0.0 {
            NoiseModel::SqrtRange
        } else {
            NoiseModel::Constant
        },
        // The warnings other than the given-bias test are not used here, and the mirror
        // check would double the cost.
        diagnostics: false,
        ..MlOptions::default()
    }
}

/// One trial: the clock phase (Monte Carlo trials only: U(0, FREQ(1)) added to every
/// target's t_ref, so the reports fall at other points of the track) and the simulation
/// seed come from the trial's own stream; both locators get the same reports, sampled
/// track and sound speed.
fn one_trial(
    base: &Scenario,
    monte_carlo: bool,
    seed: u64,
    key: u64,
) -> Result<TrialErrors, SimError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(key);
    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let sim_seed = rng.next_u64();
    let shifted;
    let sc = if monte_carlo {
        let mut s = base.clone();
        let phase = u * s.field.freq_change_s;
        for t in &mut s.targets {
            t.t_ref += phase;
        }
        shifted = s;
        &shifted
    } else {
        base
    };
    let sim = simulate(sc, sim_seed)?;
    let tracks = sim.locator_tracks();
    let mut out = [SensorTrial::default(); 3];
    for (o, t) in out.iter_mut().zip(&sim.truth) {
        let data = sim.sensor_data(&t.sensor, &tracks);
        let truth_bias = t.bias_deg.to_radians();
        let err = |x: f64, y: f64| (x - t.x).hypot(y - t.y);
        if let Ok(s) = locate_classic(&data, &sim.locator.options_for(truth_bias)) {
            o.classic = Some(err(s.x, s.y));
            let n = s.pass_positions.len();
            if n >= 2 {
                let (a, b) = (s.pass_positions[n - 2], s.pass_positions[n - 1]);
                o.classic_last_step = (b.0 - a.0).hypot(b.1 - a.1);
            }
        }
        let opts = ml_options(&sim, sc, truth_bias);
        let ml = locate_ml(&data, &opts).ok();
        o.ml = ml.as_ref().map(|s| err(s.x, s.y));
        o.ml_overruled = ml.as_ref().is_some_and(|s| {
            s.warnings
                .iter()
                .any(|w| matches!(w, Warning::GivenBiasRejected { .. }))
        });
        // Where the given bias stood, the tested fit is the trusted one.
        o.ml_trust = if o.ml_overruled {
            let trust = MlOptions {
                check_given_bias: false,
                ..opts
            };
            locate_ml(&data, &trust).ok().map(|s| err(s.x, s.y))
        } else {
            o.ml
        };
    }
    Ok(out)
}

/// Runs every run of Table 1 under its four conditions; `trials` Monte Carlo trials per
/// random cell, seeded `seed`. `tick` is called once per simulated trial (from any
/// thread); [`total_trials`] says how many there are.
pub fn run_table1(
    trials: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<Table1Result, Table1Error> {
    let all: Vec<u32> = TABLE1.iter().map(|r| r.run).collect();
    run_table1_runs(&all, trials, seed, tick)
}

/// One (row, condition) of the table with its jobs.
struct Group<'a> {
    row: &'a Table1Row,
    ci: usize,
    sc: Scenario,
    /// Monte Carlo trials (0 for a run without Monte Carlo).
    mc: usize,
}

/// Runs the runs numbered `runs` (in table order, each once) as [`run_table1`] does; a
/// run's numbers do not depend on which others run with it, but the Holm correction of
/// the verdicts covers only the cells run.
pub fn run_table1_runs(
    runs: &[u32],
    trials: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<Table1Result, Table1Error> {
    if let Some(&bad) = runs
        .iter()
        .find(|&&r| !(1..=TABLE1.len() as u32).contains(&r))
    {
        return Err(Table1Error::UnknownRun(bad));
    }
    if trials == 0 {
        return Err(Table1Error::NoTrials(trials));
    }
    if trials > MAX_TRIALS {
        return Err(Table1Error::TooManyTrials(trials));
    }
    let sim_err = |row: &Table1Row, ci: usize| {
        let condition = CONDITIONS[ci].label();
        let run = row.run;
        move |error| Table1Error::Sim {
            run,
            condition,
            error,
        }
    };
    let mut groups = Vec::new();
    for row in TABLE1.iter().filter(|r| runs.contains(&r.run)) {
        for (ci, &cond) in CONDITIONS.iter().enumerate() {
            let sc = scenario(row, cond).map_err(sim_err(row, ci))?;
            let mc = if row.is_monte_carlo() { trials } else { 0 };
            groups.push(Group { row, ci, sc, mc });
        }
    }
    // Each group's single run (if any) first, then its Monte Carlo trials.
    let jobs: Vec<(usize, usize)> = groups
        .iter()
        .enumerate()
        .flat_map(|(g, gr)| {
            let single = gr.row.is_deterministic().then_some((g, SINGLE_TRIAL));
            single.into_iter().chain((0..gr.mc).map(move |k| (g, k)))
        })
        .collect();
    // The order of `collect` is the order of `jobs`, whatever thread ran each.
    let results: Vec<TrialErrors> = jobs
        .par_iter()
        .map(|&(g, k)| {
            let gr = &groups[g];
            let out = one_trial(
                &gr.sc,
                k != SINGLE_TRIAL,
                seed,
                stream(gr.row.run, gr.ci, k),
            )
            .map_err(sim_err(gr.row, gr.ci));
            tick();
            out
        })
        .collect::<Result<_, _>>()?;

    let mut rows = Vec::with_capacity(TABLE1.len());
    let mut at = 0;
    for chunk in groups.chunks(CONDITIONS.len()) {
        let row = *chunk[0].row;
        let mut cells = Vec::with_capacity(12);
        for gr in chunk {
            let single = if row.is_deterministic() {
                at += 1;
                Some(results[at - 1])
            } else {
                None
            };
            let mc = &results[at..at + gr.mc];
            at += gr.mc;
            for d in 0..DISTANCES.len() {
                let single = single.map(|s| s[d]);
                let mc: Vec<SensorTrial> = mc.iter().map(|t| t[d]).collect();
                cells.push(make_cell(&row, gr.ci * 3 + d, single, &mc));
            }
        }
        let trials = chunk[0].mc.max(1);
        rows.push(RowResult { row, trials, cells });
    }
    stats::holm(
        rows.iter_mut()
            .flat_map(|r| &mut r.cells)
            .filter_map(|c| c.test.as_mut()),
    );
    stats::holm(
        rows.iter_mut()
            .flat_map(|r| &mut r.cells)
            .filter_map(|c| c.test_trust.as_mut()),
    );
    for r in &mut rows {
        for (i, c) in r.cells.iter_mut().enumerate() {
            if c.unsettled.is_some() {
                c.unsettled = Some(npass_sequence(&r.row, i).map_err(sim_err(&r.row, i / 3))?);
            }
            c.notes = notes::notes(&r.row, i, c);
            if c.notes.is_empty()
                && i < 6
                && c.class == Class::Informative
                && c.agrees == Some(false)
            {
                c.npass = Some(npass_sequence(&r.row, i).map_err(sim_err(&r.row, i / 3))?);
                c.notes.push(Note::Unexplained);
            }
        }
    }
    Ok(Table1Result { trials, seed, rows })
}

/// Classic's radial error in cell `cell` of `row` (single run) after NPASS = 1 ..=
/// [`NPASS_SHOWN`] passes, each a run of its own.
pub fn npass_sequence(row: &Table1Row, cell: usize) -> Result<Vec<Option<f64>>, SimError> {
    let sc = scenario(row, CONDITIONS[cell / 3])?;
    let sim = simulate(&sc, 0)?;
    let tracks = sim.locator_tracks();
    let t = &sim.truth[cell % 3];
    let data = sim.sensor_data(&t.sensor, &tracks);
    let base = sim.locator.options_for(t.bias_deg.to_radians());
    Ok((1..=NPASS_SHOWN)
        .map(|passes| {
            let opts = ClassicOptions { passes, ..base };
            locate_classic(&data, &opts)
                .ok()
                .map(|s| (s.x - t.x).hypot(s.y - t.y))
        })
        .collect())
}

fn make_cell(row: &Table1Row, i: usize, single: Option<SensorTrial>, mc: &[SensorTrial]) -> Cell {
    let printed_text = row.printed[i];
    let printed = row.printed_value(i);
    let set = CONDITIONS[i / 3].bias == BiasCondition::Set;
    // The statistics come from the Monte Carlo trials, or from the single run alone.
    let trials: Vec<SensorTrial> = if mc.is_empty() {
        single.into_iter().collect()
    } else {
        mc.to_vec()
    };
    let col = |f: fn(&SensorTrial) -> Option<f64>| trials.iter().map(f).collect::<Vec<_>>();
    let (classic_v, ml_v, trust_v) = (col(|t| t.classic), col(|t| t.ml), col(|t| t.ml_trust));
    let c = Stat::of(&classic_v);
    let m = Stat::of(&ml_v);
    let ml_trust = set.then(|| Stat::of(&trust_v));
    // Below a centimetre both locators are at the bins' floor and the ratio says nothing.
    let over = |x: &Stat| (c.mean >= 0.01 && x.mean.is_finite()).then(|| x.mean / c.mean);
    let ratio = over(&m);
    let ratio_trust = ml_trust.as_ref().and_then(over);
    let is_mc = !mc.is_empty();
    let test = is_mc.then(|| paired_test(&classic_v, &ml_v));
    let test_trust = (is_mc && set).then(|| paired_test(&classic_v, &trust_v));
    let printed_percentile = if is_mc {
        printed.map(|p| {
            let ok: Vec<f64> = classic_v.iter().flatten().copied().collect();
            let below = ok.iter().filter(|&&e| e < p).count() as f64;
            let tied = ok.iter().filter(|&&e| e == p).count() as f64;
            (below + 0.5 * tied) / ok.len().max(1) as f64
        })
    } else {
        None
    };
    let single = single.map(|s| Single {
        classic: s.classic,
        classic_last_step: s.classic_last_step,
        ml: s.ml,
        ml_overruled: s.ml_overruled,
        ml_trust: if set { s.ml_trust } else { None },
    });
    let class = class(row, i);
    let scored = single.and_then(|s| s.classic);
    let (within, agrees) = match class {
        Class::Informative | Class::BinsClock0 => {
            let w = scored.and_then(|v| score::within(v, printed_text));
            (w, Some(w == Some(0)))
        }
        Class::Construction(k) => (
            None,
            Some(scored.is_some_and(|v| (v - k.expected()).abs() <= Construction::TOLERANCE_M)),
        ),
        Class::Draw => (None, None),
    };
    let unsettled = single.and_then(|s| {
        let e = s.classic?;
        let moving = s.classic_last_step > UNSETTLED_M.max(UNSETTLED_FRACTION * e);
        // Filled in by `run_table1` once the table is run.
        moving.then(Vec::new)
    });
    Cell {
        printed,
        printed_text,
        doubt: printed::doubt(row.run, i),
        classic: c,
        ml: m,
        ml_overruled: trials.iter().filter(|t| t.ml_overruled).count(),
        ml_trust,
        ratio,
        ratio_trust,
        test,
        test_trust,
        printed_percentile,
        single,
        class,
        within,
        agrees,
        unsettled,
        npass: None,
        notes: Vec::new(),
    }
}
