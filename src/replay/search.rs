//! The search over joint settings: a [`Problem`] (what each camera would see under each of its settings),
//! the objective f(S) = w_t · Σ_targets E[I] + w_e · Σ_cells I_cell of a set S of (camera, setting) looks,
//! exhaustive search, and greedy search with lazy evaluation and coordinate-ascent refinement, each
//! decision with the bound OPT ≤ f(S) + Σ_c max_a Δ((c, a) | S).
//!
//! The bound: f extends to any set of looks (a camera with two settings is two independent sensors). Where
//! f is monotone and submodular on that ground set — the target term is (ln det of a sum of PSD terms, in
//! expectation over independent detections) — f(OPT) ≤ f(S ∪ OPT) ≤ f(S) + Σ_{e ∈ OPT} Δ(e | S), and OPT
//! has one look per camera. The exploration term (eq. (10) through 1 − Π(1 − p_d,c)) is not submodular in
//! general, so with exploration the bound is the standard one, reported, not a guarantee; the tests check
//! it against exhaustive search.

use crate::kalman::KalmanError;
use crate::replay::information::{
    binary_entropy, cell_information_with_false_alarms, expected_target_information_whitened, paper_target_information,
    prior_factor, whiten, whitened_information, Sensor,
};
use crate::replay::params::Objective;
use nalgebra::Matrix4;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// How one camera under one setting would see one target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetLook {
    /// Index into [`Problem::targets`].
    pub target: usize,
    /// Visibility w_c(a): the probability that the observation falls in the view (and is not occluded).
    pub w: f64,
    /// Hᵀ R⁻¹ H of the observation (foot pixel or box) linearised at the predicted mean.
    pub information: Matrix4<f64>,
}

/// What one camera under one setting would see: targets it might observe and cells it might detect a new
/// target in (cell index, probability of detection if a target is there), both sorted by index, and a
/// constant reward for the setting itself (`mi-zoomout`'s reward for zooming out; 0 otherwise).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Look {
    pub targets: Vec<TargetLook>,
    pub cells: Vec<(usize, f64)>,
    pub bonus_nats: f64,
}

/// One decision's input: the targets' predicted covariances, the cells' existence probabilities, and per
/// camera per setting what it would see.
#[derive(Clone, Debug)]
pub struct Problem {
    pub targets: Vec<Matrix4<f64>>,
    pub cells: Vec<f64>,
    /// `looks[camera][setting]`.
    pub looks: Vec<Vec<Look>>,
    pub objective: Objective,
    pub weight_targets: f64,
    pub weight_exploration: f64,
    pub exact_max_cameras: usize,
    /// The detector's false-alarm probability per look at a cell (0: none).
    pub false_alarm_per_cell: f64,
}

/// The terms of the objective, nats (unweighted).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terms {
    pub targets_nats: f64,
    pub exploration_nats: f64,
    /// The settings' constant rewards (`mi-zoomout`).
    pub bonus_nats: f64,
}

impl Terms {
    fn minus(self, other: Terms) -> Terms {
        Terms {
            targets_nats: self.targets_nats - other.targets_nats,
            exploration_nats: self.exploration_nats - other.exploration_nats,
            bonus_nats: self.bonus_nats - other.bonus_nats,
        }
    }
}

impl Problem {
    /// w_t · targets + w_e · exploration + rewards.
    pub fn total(&self, t: Terms) -> f64 {
        self.weight_targets * t.targets_nats + self.weight_exploration * t.exploration_nats + t.bonus_nats
    }

    /// The number of joint settings, saturating.
    pub fn joint_settings(&self) -> u64 {
        self.looks
            .iter()
            .fold(1u64, |acc, l| acc.saturating_mul(l.len() as u64))
    }

    /// The terms of a set of looks `(camera, setting)` (a camera may appear more than once).
    pub fn evaluate(&self, looks: &[(usize, usize)]) -> Result<Terms, KalmanError> {
        let prep = Prepared::new(self)?;
        let mut acc = Accumulator::new(self, &prep);
        for &(c, a) in looks {
            acc.add(c, a);
        }
        Ok(acc.terms())
    }
}

/// What a decision computes once: each target's prior factor, and each look's gain on an empty set of
/// looks — per target it may see, and summed over its cells — so that a gain needs fresh work only for
/// the targets and cells that looks already chosen also cover.
struct Prepared {
    /// `[camera][setting][i]`: the look's i-th target's visibility and whitened information Lᵀ J L.
    sensors: Vec<Vec<Vec<Sensor>>>,
    /// `[camera][setting][i]`: the gain of the look's i-th target on its own.
    lone_targets: Vec<Vec<Vec<f64>>>,
    /// `[camera][setting]`: the look's cells' information on their own, summed.
    lone_cells: Vec<Vec<f64>>,
    /// `[camera][setting][i]`: the information of the look's i-th cell on its own, kept when all looks
    /// together have at most [`LONE_CELLS_KEPT`] cells (empty otherwise: recomputed where needed).
    lone_per_cell: Vec<Vec<Vec<f64>>>,
}

/// The most (look, cell) pairs whose lone information a decision keeps (8 bytes each).
const LONE_CELLS_KEPT: usize = 1 << 22;

impl Prepared {
    fn new(problem: &Problem) -> Result<Prepared, KalmanError> {
        let factors = problem
            .targets
            .iter()
            .map(prior_factor)
            .collect::<Result<Vec<_>, _>>()?;
        let sensors = problem
            .looks
            .iter()
            .map(|settings| {
                settings
                    .iter()
                    .map(|look| {
                        look.targets
                            .iter()
                            .map(|l| Sensor {
                                q: l.w,
                                information: whiten(&factors[l.target], &l.information),
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let mut p = Prepared {
            sensors,
            lone_targets: Vec::new(),
            lone_cells: Vec::new(),
            lone_per_cell: Vec::new(),
        };
        let pairs: usize = problem.looks.iter().flatten().map(|l| l.cells.len()).sum();
        let keep = pairs <= LONE_CELLS_KEPT;
        let mut lone_per_cell = Vec::new();
        let (targets, cells): (Vec<Vec<Vec<f64>>>, Vec<Vec<f64>>) = problem
            .looks
            .iter()
            .enumerate()
            .map(|(c, settings)| {
                let targets = (0..settings.len())
                    .map(|a| {
                        p.sensors[c][a]
                            .iter()
                            .map(|s| target_term(problem, &[], Some(s)))
                            .collect()
                    })
                    .collect();
                let per_cell: Vec<Vec<f64>> = settings.iter().map(|look| lone_cells(problem, look)).collect();
                let cells = per_cell.iter().map(|v| v.iter().sum()).collect();
                if keep {
                    lone_per_cell.push(per_cell);
                }
                (targets, cells)
            })
            .unzip();
        p.lone_targets = targets;
        p.lone_cells = cells;
        p.lone_per_cell = lone_per_cell;
        Ok(p)
    }
}

/// A target's term given its (whitened) looks so far and possibly one more. The paper's formula is
/// invariant under the whitening too (|I − w K H| is a similarity invariant), so both objectives take the
/// identity as the prior here.
fn target_term(problem: &Problem, looks: &[Sensor], extra: Option<&Sensor>) -> f64 {
    let sensors: smallvec::SmallVec<[Sensor; 12]> = looks.iter().chain(extra).copied().collect();
    match problem.objective {
        Objective::Exact => expected_target_information_whitened(&sensors, problem.exact_max_cameras),
        Objective::Paper => paper_target_information(&Matrix4::identity(), &sensors),
    }
}

/// Each of a look's cells' information with that look and no other (eq. (10) with false alarms, with the entropies
/// of repeated detection chances remembered).
fn lone_cells(problem: &Problem, look: &Look) -> Vec<f64> {
    let pf = problem.false_alarm_per_cell;
    let h_pf = binary_entropy(pf);
    let mut h_detect = EntropyMemo::new();
    look.cells
        .iter()
        .map(|&(k, pd)| {
            let detect = 1.0 - (1.0 - pd) * (1.0 - pf);
            cell_information_given(problem.cells[k], detect, pf, h_detect.get(detect), h_pf)
        })
        .collect()
}

/// [`cell_information_with_false_alarms`] with the entropies of the detection and false-alarm chances
/// given (the same expression, so the same bits).
fn cell_information_given(p_exist: f64, p_detect: f64, p_false: f64, h_detect: f64, h_false: f64) -> f64 {
    let d = p_exist * p_detect + (1.0 - p_exist) * p_false;
    (binary_entropy(d) - p_exist * h_detect - (1.0 - p_exist) * h_false).max(0.0)
}

/// The binary entropy of the last value asked, kept.
struct EntropyMemo {
    x: u64,
    h: f64,
}

impl EntropyMemo {
    fn new() -> Self {
        EntropyMemo {
            x: f64::NAN.to_bits(),
            h: f64::NAN,
        }
    }

    fn get(&mut self, x: f64) -> f64 {
        if x.to_bits() != self.x {
            self.x = x.to_bits();
            self.h = binary_entropy(x);
        }
        self.h
    }
}

/// A target's subsets of detecting looks: each with its probability and summed whitened information.
type Subsets = Vec<(f64, Matrix4<f64>)>;

/// f(S) kept incrementally: per target its possible observations and current term, per cell
/// Π (1 − p_d,c), Π (1 − p_f), whether a look covers it, and its current term, and the rewards.
#[derive(Clone)]
struct Accumulator<'a> {
    problem: &'a Problem,
    prep: &'a Prepared,
    sensors: Vec<Vec<Sensor>>,
    /// Per target, while its exact expectation enumerates every subset of its looks with room for one
    /// more (the exact objective, fewer live looks than `exact_max_cameras`): each subset D of the looks
    /// that detect with its probability and Σ_{c∈D} K_c, so that one more look x costs one determinant
    /// per subset, E[I(S ∪ x)] = q_x·Σ_D w_D·I(D ∪ x) + (1 − q_x)·E[I(S)].
    subsets: Vec<Option<Subsets>>,
    target_terms: Vec<f64>,
    miss: Vec<f64>,
    quiet: Vec<f64>,
    covered: Vec<bool>,
    cell_terms: Vec<f64>,
    bonus: f64,
}

impl<'a> Accumulator<'a> {
    fn new(problem: &'a Problem, prep: &'a Prepared) -> Self {
        Accumulator {
            problem,
            prep,
            sensors: vec![Vec::new(); problem.targets.len()],
            subsets: vec![
                (problem.objective == Objective::Exact).then(|| vec![(1.0, Matrix4::zeros())]);
                problem.targets.len()
            ],
            target_terms: vec![0.0; problem.targets.len()],
            miss: vec![1.0; problem.cells.len()],
            quiet: vec![1.0; problem.cells.len()],
            covered: vec![false; problem.cells.len()],
            cell_terms: vec![0.0; problem.cells.len()],
            bonus: 0.0,
        }
    }

    /// A cell's term with one more look of detection chance `pd` (the look may also raise a false alarm).
    fn cell_term(&self, k: usize, pd: f64) -> f64 {
        let pf = self.problem.false_alarm_per_cell;
        let (miss, quiet) = (self.miss[k] * (1.0 - pd) * (1.0 - pf), self.quiet[k] * (1.0 - pf));
        cell_information_with_false_alarms(self.problem.cells[k], 1.0 - miss, 1.0 - quiet)
    }

    /// Δ((c, a) | S), split into its terms: the look's gains on its own, corrected where S already sees
    /// the same targets or cells.
    fn gain(&self, c: usize, a: usize) -> Terms {
        let look = &self.problem.looks[c][a];
        let mut g = Terms {
            bonus_nats: look.bonus_nats,
            exploration_nats: self.prep.lone_cells[c][a],
            ..Terms::default()
        };
        for (i, l) in look.targets.iter().enumerate() {
            let extra = &self.prep.sensors[c][a][i];
            g.targets_nats += if self.sensors[l.target].is_empty() {
                self.prep.lone_targets[c][a][i]
            } else if let Some(subsets) = &self.subsets[l.target] {
                self.target_gain(subsets, self.target_terms[l.target], extra)
            } else {
                target_term(self.problem, &self.sensors[l.target], Some(&self.prep.sensors[c][a][i]))
                    - self.target_terms[l.target]
            };
        }
        let pf = self.problem.false_alarm_per_cell;
        let h_pf = binary_entropy(pf);
        // Along a look's cells the detection chance and the cells' false-alarm history repeat: their
        // entropies are remembered, the same function of the same value (the same bits).
        let (mut h_lone, mut h_quiet, mut h_detect) = (EntropyMemo::new(), EntropyMemo::new(), EntropyMemo::new());
        let kept = self.prep.lone_per_cell.get(c).map(|settings| &settings[a]);
        for (i, &(k, pd)) in look.cells.iter().enumerate() {
            if self.covered[k] {
                let p = self.problem.cells[k];
                // As `cell_term`, with the entropies of repeated chances remembered.
                let detect = 1.0 - self.miss[k] * (1.0 - pd) * (1.0 - pf);
                let false_alarm = 1.0 - self.quiet[k] * (1.0 - pf);
                let with =
                    cell_information_given(p, detect, false_alarm, h_detect.get(detect), h_quiet.get(false_alarm));
                // As `lone_cells`.
                let lone = match kept {
                    Some(kept) => kept[i],
                    None => {
                        let lone_detect = 1.0 - (1.0 - pd) * (1.0 - pf);
                        cell_information_given(p, lone_detect, pf, h_lone.get(lone_detect), h_pf)
                    }
                };
                g.exploration_nats += with - self.cell_terms[k] - lone;
            }
        }
        g
    }

    /// A target's gain from one more (whitened) look given its subsets and its current term.
    fn target_gain(&self, subsets: &[(f64, Matrix4<f64>)], current: f64, extra: &Sensor) -> f64 {
        if extra.q <= 0.0 {
            return 0.0;
        }
        let with: f64 = subsets
            .iter()
            .map(|(w, j)| w * whitened_information(&(j + extra.information)))
            .sum();
        if extra.q >= 1.0 {
            with - current
        } else {
            extra.q * (with - current)
        }
    }

    fn add(&mut self, c: usize, a: usize) {
        let look = &self.problem.looks[c][a];
        for (i, l) in look.targets.iter().enumerate() {
            let s = self.prep.sensors[c][a][i];
            self.target_terms[l.target] = target_term(self.problem, &self.sensors[l.target], Some(&s));
            self.sensors[l.target].push(s);
            let live = self.sensors[l.target].iter().filter(|s| s.q > 0.0).count();
            let subsets = &mut self.subsets[l.target];
            if live >= self.problem.exact_max_cameras {
                *subsets = None;
            } else if let Some(subsets) = subsets {
                add_to_subsets(subsets, &s);
            }
        }
        for &(k, pd) in &look.cells {
            self.cell_terms[k] = self.cell_term(k, pd);
            self.miss[k] *= (1.0 - pd) * (1.0 - self.problem.false_alarm_per_cell);
            self.quiet[k] *= 1.0 - self.problem.false_alarm_per_cell;
            self.covered[k] = true;
        }
        self.bonus += look.bonus_nats;
    }

    fn terms(&self) -> Terms {
        Terms {
            targets_nats: self.target_terms.iter().sum(),
            exploration_nats: self.cell_terms.iter().sum(),
            bonus_nats: self.bonus,
        }
    }
}

/// The subsets of a target's looks and their information after one more look `s` (it detects with
/// probability q: each subset splits in two, or takes it in when q ≥ 1).
fn add_to_subsets(subsets: &mut Subsets, s: &Sensor) {
    if s.q <= 0.0 {
        return;
    }
    if s.q >= 1.0 {
        subsets.iter_mut().for_each(|(_, j)| *j += s.information);
        return;
    }
    let detected: Vec<(f64, Matrix4<f64>)> = subsets
        .iter()
        .map(|(w, j)| (w * s.q, j + s.information))
        .filter(|(w, _)| *w > 0.0)
        .collect();
    subsets.iter_mut().for_each(|(w, _)| *w *= 1.0 - s.q);
    subsets.retain(|(w, _)| *w > 0.0);
    subsets.extend(detected);
}

/// One camera's part of a decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPart {
    /// Index of the chosen setting.
    pub setting: usize,
    /// f(S) − f(S without this camera), split into terms: what this camera adds given the others.
    pub marginal: Terms,
    /// max_a Δ((c, a) | S) (weighted): the most a further look of this camera could add.
    pub best_extra_gain_nats: f64,
    /// The runner-up setting given the others and its weighted objective, when the camera has one.
    pub runner_up: Option<(usize, f64)>,
}

/// A joint decision with its value and the bound on the optimum.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    pub cameras: Vec<CameraPart>,
    pub terms: Terms,
    /// f(S), weighted.
    pub total_nats: f64,
    /// f(S) + Σ_c max_a Δ((c, a) | S): no joint setting is worth more (when f is submodular).
    pub bound_nats: f64,
    /// Objective evaluations (full or marginal) the search made; a gain recalled because nothing it depends
    /// on changed (a current lazy entry, a repeated sweep, the runner-ups of the last sweep) counts, so the
    /// count measures the search, not its caches.
    pub evaluations: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    #[error(transparent)]
    Kalman(#[from] KalmanError),
    #[error("exact search over {joint} joint settings exceeds the limit of {limit} (use --search greedy)")]
    TooLarge { joint: u64, limit: u64 },
    #[error("camera {camera} has no settings")]
    NoSettings { camera: usize },
}

fn check(problem: &Problem) -> Result<(), SearchError> {
    match problem.looks.iter().position(|l| l.is_empty()) {
        Some(camera) => Err(SearchError::NoSettings { camera }),
        None => Ok(()),
    }
}

/// The terms, the cameras' parts and the bound of a fixed joint setting.
pub fn assess(problem: &Problem, settings: &[usize]) -> Result<Decision, SearchError> {
    check(problem)?;
    let prep = Prepared::new(problem)?;
    Ok(assess_prepared(problem, &prep, settings, &[]))
}

/// One camera's sweep of its settings given the other cameras' (coordinate ascent): the joint setting
/// it started from, the others' terms, and each setting's weighted gain given the others.
#[derive(Clone)]
struct Sweep {
    settings: Vec<usize>,
    others: Terms,
    gains: Vec<f64>,
}

impl Sweep {
    /// Camera `c`'s sweep given the others of `settings`.
    fn new(problem: &Problem, prep: &Prepared, settings: &[usize], c: usize) -> Sweep {
        let mut others = Accumulator::new(problem, prep);
        for (c2, &a2) in settings.iter().enumerate().filter(|(c2, _)| *c2 != c) {
            others.add(c2, a2);
        }
        Sweep {
            settings: settings.to_vec(),
            others: others.terms(),
            gains: (0..problem.looks[c].len())
                .map(|a| problem.total(others.gain(c, a)))
                .collect(),
        }
    }
}

/// `sweeps[c]`, when given, is camera c's sweep; it is used when it started from `settings` (the same
/// computation, so the same bits).
fn assess_prepared(problem: &Problem, prep: &Prepared, settings: &[usize], sweeps: &[Option<Sweep>]) -> Decision {
    let mut full = Accumulator::new(problem, prep);
    for (c, &a) in settings.iter().enumerate() {
        full.add(c, a);
    }
    let terms = full.terms();
    let total_nats = problem.total(terms);
    let mut evaluations = 0u64;
    let mut cameras = Vec::with_capacity(settings.len());
    let mut bound_nats = total_nats;
    for (c, &a) in settings.iter().enumerate() {
        let sweep = match sweeps.get(c) {
            Some(Some(s)) if s.settings == settings => s.clone(),
            _ => Sweep::new(problem, prep, settings, c),
        };
        let marginal = terms.minus(sweep.others);
        let mut best_extra = 0.0f64;
        let mut runner_up: Option<(usize, f64)> = None;
        for a2 in 0..problem.looks[c].len() {
            best_extra = best_extra.max(problem.total(full.gain(c, a2)));
            if a2 != a {
                let value = problem.total(sweep.others) + sweep.gains[a2];
                if runner_up.is_none_or(|(_, v)| value > v) {
                    runner_up = Some((a2, value));
                }
            }
            evaluations += 2;
        }
        bound_nats += best_extra;
        cameras.push(CameraPart {
            setting: a,
            marginal,
            best_extra_gain_nats: best_extra,
            runner_up,
        });
    }
    Decision {
        cameras,
        terms,
        total_nats,
        bound_nats,
        evaluations,
    }
}

/// Exhaustive search over every joint setting, depth first: each camera's setting is added to the
/// looks of the cameras before it, and the last camera's settings are scored by their gains on those;
/// ties go to the first in lexicographic order of the settings' indices (camera 0 most significant).
pub fn exact(problem: &Problem, limit: u64) -> Result<Decision, SearchError> {
    check(problem)?;
    let joint = problem.joint_settings();
    if joint > limit {
        return Err(SearchError::TooLarge { joint, limit });
    }
    let prep = Prepared::new(problem)?;
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut current = vec![0usize; problem.looks.len()];
    let mut evaluations = 0u64;
    descend(
        problem,
        &Accumulator::new(problem, &prep),
        0,
        &mut current,
        &mut best,
        &mut evaluations,
    );
    let (_, settings) = best.expect("at least one joint setting was evaluated");
    let mut d = assess_prepared(problem, &prep, &settings, &[]);
    d.evaluations += evaluations;
    Ok(d)
}

fn descend(
    problem: &Problem,
    acc: &Accumulator<'_>,
    camera: usize,
    current: &mut Vec<usize>,
    best: &mut Option<(f64, Vec<usize>)>,
    evaluations: &mut u64,
) {
    let last = camera + 1 == problem.looks.len();
    let base = problem.total(acc.terms());
    for a in 0..problem.looks[camera].len() {
        current[camera] = a;
        if last {
            let value = base + problem.total(acc.gain(camera, a));
            *evaluations += 1;
            if best.as_ref().is_none_or(|(v, _)| value > *v) {
                *best = Some((value, current.clone()));
            }
        } else {
            let mut next = acc.clone();
            next.add(camera, a);
            descend(problem, &next, camera + 1, current, best, evaluations);
        }
    }
}

/// A candidate in the lazy greedy's queue: an upper bound on its gain (its gain when last computed), then
/// the lower camera and setting first on ties; `round` is the number of looks chosen when it was computed
/// (the order ignores it).
struct Candidate {
    gain: f64,
    camera: usize,
    setting: usize,
    round: usize,
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Candidate {}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        self.gain
            .total_cmp(&other.gain)
            .then_with(|| other.camera.cmp(&self.camera))
            .then_with(|| other.setting.cmp(&self.setting))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Greedy search: repeatedly the (camera, setting) of largest gain among cameras without a setting, with
/// lazy evaluation (a candidate's last gain bounds its current one when f is submodular, so it is
/// recomputed only when it reaches the top); then coordinate ascent — each camera in turn takes its best
/// setting given the others — until no camera improves (at most `max_passes` passes).
pub fn greedy(problem: &Problem, max_passes: usize) -> Result<Decision, SearchError> {
    check(problem)?;
    let prep = Prepared::new(problem)?;
    let n = problem.looks.len();
    let mut evaluations = 0u64;
    let mut acc = Accumulator::new(problem, &prep);
    let mut heap = BinaryHeap::new();
    for (camera, looks) in problem.looks.iter().enumerate() {
        for setting in 0..looks.len() {
            let gain = problem.total(acc.gain(camera, setting));
            evaluations += 1;
            heap.push(Candidate {
                gain,
                camera,
                setting,
                round: 0,
            });
        }
    }
    let mut settings: Vec<Option<usize>> = vec![None; n];
    let mut assigned = 0;
    while assigned < n {
        let Some(top) = heap.pop() else { break };
        if settings[top.camera].is_some() {
            continue;
        }
        // A gain computed since the last choice is current (and, at the top, taken): only stale ones are
        // recomputed; the count is the search's, a current gain counting as its evaluation.
        let fresh = if top.round == assigned {
            top
        } else {
            Candidate {
                gain: problem.total(acc.gain(top.camera, top.setting)),
                round: assigned,
                ..top
            }
        };
        evaluations += 1;
        if heap.peek().is_none_or(|next| fresh >= *next) {
            acc.add(fresh.camera, fresh.setting);
            settings[fresh.camera] = Some(fresh.setting);
            assigned += 1;
        } else {
            heap.push(fresh);
        }
    }
    let mut settings: Vec<usize> = settings.into_iter().map(|s| s.unwrap_or(0)).collect();

    // A camera's sweep from the same joint setting as its last is that sweep again: it is kept, and
    // counted as the evaluations it made.
    let mut sweeps: Vec<Option<Sweep>> = vec![None; n];
    for _ in 0..max_passes {
        let mut changed = false;
        for c in 0..n {
            if sweeps[c].as_ref().is_none_or(|s| s.settings != settings) {
                sweeps[c] = Some(Sweep::new(problem, &prep, &settings, c));
            }
            let gains = &sweeps[c].as_ref().expect("swept").gains;
            let mut best = (gains[settings[c]], settings[c]);
            evaluations += 1;
            for (a, &g) in gains.iter().enumerate() {
                if a == settings[c] {
                    continue;
                }
                evaluations += 1;
                // A strict improvement beyond rounding, so that ascent ends.
                if g > best.0 + 1e-12 * best.0.abs().max(1.0) {
                    best = (g, a);
                }
            }
            if best.1 != settings[c] {
                settings[c] = best.1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let mut d = assess_prepared(problem, &prep, &settings, &sweeps);
    d.evaluations += evaluations;
    Ok(d)
}
