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
//!
//! At the scale of a site (tens to a hundred cameras), two things keep a decision fast:
//!
//! - **Components, exactly.** Cameras that share no target and no cell (over all their settings) do not
//!   interact: a look's gain depends only on the looks of its own component of the camera–target–cell
//!   graph ([`components`]). [`greedy_in`] and [`exact_in`] search each component alone and put the
//!   decisions together: the same choices as the whole search, the same values to rounding (the sums are
//!   taken per component, so their last bits may differ; with one component they are the same bits).
//!   [`greedy_reference_in`] is the search as it was, the whole network at once, kept as the reference.
//! - **Bounded subsets, where a target is seen by many looks.** A target seen by more live looks than
//!   `exact_max_cameras` costs 2^m determinants per gain in the exact expectation over which looks
//!   detect. [`greedy_bounded_in`] enumerates the subsets depth first and brackets a subtree's
//!   expectation without enumerating it: above by Jensen on the concave ln det, ½·ln|I + J + Σ q K|;
//!   below by the looks in order, each adding at least its gain with every look before it detecting
//!   ([`crate::replay::information::expected_target_information_bounded`]). Where the subtree's weight
//!   times its bracket's width fits in what is left of the tolerance, the subtree is taken at its upper
//!   end; elsewhere it is enumerated, so the enumeration goes only where the bounds cannot settle the
//!   value (below the miss of a look that almost surely sees, one bracket stands for the whole subtree). Every bounded value is an upper
//!   bound of the exact one, so wherever the logged bound holds for the objective the search used it holds
//!   for the exact objective too, and the decision's `loss_bound_nats` (the chosen settings' bracket
//!   widths, weighted by their subtrees' probabilities; at most the tolerance per target) is the most the
//!   chosen settings may be worth less than `total_nats` under the exact objective: what the approximation
//!   may cost against it. It is 0 wherever the exact path decided (a tolerance of 0, or no target with more
//!   live looks than the expectation enumerates); targets seen by fewer looks keep the incremental exact
//!   expectation (the subsets kept per target, one determinant per subset for a new look).
//!
//! - **Decisions by intervals, where a target folds looks in** (`Prepared::interval`: the exact objective,
//!   a target more cameras may see than its expectation enumerates; never the reference). A gain is then
//!   held as an interval ([`Accumulator::gain_interval`]): every part as the exact gain computes it but a
//!   folded target's term with the look, which is bracketed without its 2^m subsets, and an enumerated
//!   target's part where it has [`ENUMERATED_BRACKETED`] subsets or more ([`Accumulator::part_bracket`]:
//!   the part is q·(with − current), with = Σ_D w_D·g(J_D + K_x) the expectation over its looks with x
//!   certain, bracketed the same way but not split deeper, where it costs about what its subsets do).
//!   With g(A) = ½·ln|I + A| and the looks' detections independent (look r with chance q_r, whitened
//!   information K_r), the term is E_D[g(B + Σ_{r∈D} K_r)] (B: the certain and folded looks). Above, Jensen on the
//!   concave g: g(B + Σ q_r K_r), the looks weighted by their visibilities (also the folded targets'
//!   upper bound in [`Accumulator::upper_gain`], in place of ½·ln|I + Σ K + K_x|). Below, the mean field:
//!   the expectation telescopes, E = g(B) + Σ_r q_r·E[h_r(B + S_{r−1})] with S_r the detected information
//!   of the first r looks and h_r(A) = g(A + K_r) − g(A); h_r is convex (½·∫₀¹ tr((I + A + tK_r)⁻¹K_r) dt,
//!   the inverse operator convex), so E[h_r(B + S_{r−1})] ≥ h_r(B + E S_{r−1}) and
//!   E ≥ g(B) + Σ_r q_r·[g(M_r + K_r) − g(M_r)], M_r = B + Σ_{i<r} q_i K_i. Both cost 2n + 1 determinants;
//!   the slack of each look is of order q(1 − q). An interval is first taken with every bracket at the
//!   looks' mean M = Σ q_r K_r ([`Accumulator::mean_bracket`]): the term with x lies between the term
//!   without it plus q_x·[g(M + K_x) − g(M)] (the same convexity, once) and Jensen's end, two
//!   determinants per target instead of 2n + 1 (narrower than the mean field's in 111 of the 232
//!   brackets of its test). An open interval is narrowed by splitting on which look detects first (two levels,
//!   [`crate::replay::information::conditioned_bracket`]) and then one target at a time, the widest
//!   bracket first, its mean-field bracket where it still has the one at the mean, else computed
//!   exactly on the looks it was taken on
//!   ([`GainInterval::narrow_one`]; once every target is, [`Accumulator::resolve`]: the same function,
//!   the parts summed in order, the same bits; an enumerated target's subsets are made again from the
//!   looks it had where it has more now), so that a comparison stops computing a zoom-1 view's 200
//!   targets as soon as it is decided.
//!   With a tolerance the searched term is the bounded one, which lies up to the tolerance above the
//!   enumerated term the brackets hold (a subtree bounded above a split's depth is at its own Jensen end,
//!   above the split's), so each bracket's upper end is raised by the tolerance, and an open interval is
//!   not split (a bounded term costs fewer determinants than a split) but computed target by target.
//!   [`lazy_greedy_by_intervals`] runs the exact lazy greedy's pops, recomputations and choices, taking a
//!   candidate when its lower end ranks above the next key's upper end; the sweeps take a setting when
//!   its lower end exceeds the best's threshold and skip it when its upper end does not reach it
//!   ([`ascend_by_intervals`]); the assessment skips what an interval rules out. Every comparison is
//!   decided as with exact gains, ties included (two keys of one look tie and rank by camera and
//!   setting, once their shared interval is exact: while it is open a third key may lie between its
//!   ends), so the decision is the reference's in every field and its `loss_bound_nats` is 0 with a
//!   tolerance of 0. A sweep also computes the other cameras' terms once on all of them
//!   ([`Accumulator::settle_terms`]), not on each prefix as they are added. The sweeps' other cameras
//!   are the whole set of looks, kept as the settings change, with only the cells and targets that the
//!   sweeping camera's own setting sees refolded without it ([`Accumulator::refold`]: those cells' states
//!   made again from no look in the cameras' order and settled once, each other camera's slots read only
//!   from the lowest of those cells to the highest where its settings' cells ascend, those targets' looks
//!   added again and their terms taken once; every other cell and target is the whole set's, the same bits as
//!   adding the other cameras one by one). The assessment's runner-up and extra-gain passes narrow an
//!   interval one target at a time too, until it is ruled out or exact, where they computed whole gains.
//!   Settings of one look take one initial key and one sweep bound, computed once.

use crate::hash::FastMap;
use crate::kalman::KalmanError;
use crate::replay::information::{
    added_look_bracket, binary_entropy, expected_target_information_bounded, expected_target_information_bracket,
    paper_target_information, prior_factor, whiten, whitened_information, Bounded, Sensor,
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
    /// The looks' cells numbered once for the whole run (they must be the layout's settings' cells), or
    /// `None`: each decision numbers them itself (the same values).
    pub layout: Option<LayoutUse>,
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
        let prep = Prepared::new(self, &mut Scratch::default(), Mode::REFERENCE)?;
        let mut acc = Accumulator::new(self, &prep);
        for &(c, a) in looks {
            acc.add(c, a);
        }
        Ok(acc.terms())
    }
}

/// Each camera's settings' (cell, detection chance) pairs numbered into slots, and each setting's cells as
/// runs of consecutive slots. The grid and what a setting sees of it do not change between frames (only
/// the cells' existence and the targets do), so the replay builds this once per run and every decision
/// shares it ([`Problem::layout`]); a problem without one numbers its looks' cells itself, the same way.
#[derive(Clone)]
pub struct SlotLayout {
    cameras: Vec<CameraSlots>,
}

/// One camera's part of a [`SlotLayout`].
#[derive(Clone)]
struct CameraSlots {
    /// Per setting, its cells in order as runs `first..end` of slot numbers.
    runs: Ragged<(u32, u32)>,
    /// Per slot: the pair's cell (a grid has fewer cells than a slot has numbers).
    cell: Vec<u32>,
    /// Per slot: the pair's detection chance.
    pd: Vec<f64>,
    /// Per slot: ln(1 − p_d) of the pair (−∞ for p_d = 1), what a look adds to a cell's ln Π (1 − p_d,c).
    log_miss: Vec<f64>,
    /// Whether every setting's cells are in increasing order (as [`Look::cells`] are), so that a
    /// setting's slots, read run by run, name increasing cells ([`Accumulator::refold`] reads only those
    /// between two cells).
    ascending: bool,
}

impl std::fmt::Debug for SlotLayout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let slots: Vec<usize> = self.cameras.iter().map(|c| c.cell.len()).collect();
        f.debug_struct("SlotLayout").field("slots_per_camera", &slots).finish()
    }
}

impl SlotLayout {
    /// The layout of `cells[camera][setting]`: each setting's (cell, detection chance) pairs, sorted by
    /// cell.
    pub fn new(cells: &[Vec<Vec<(usize, f64)>>]) -> SlotLayout {
        let cell_count = cells.iter().flatten().flatten().map(|&(k, _)| k + 1).max().unwrap_or(0);
        let mut last_slot: Vec<(u64, u32)> = vec![(0, NO_SLOT); cell_count];
        let cameras = cells
            .iter()
            .map(|settings| {
                let looks: Vec<&[(usize, f64)]> = settings.iter().map(|s| s.as_slice()).collect();
                CameraSlots::number(&looks, &mut last_slot)
            })
            .collect();
        SlotLayout { cameras }
    }

    /// The layout of a problem's looks' cells (what a problem without a layout numbers per decision).
    pub fn of_problem(problem: &Problem) -> SlotLayout {
        let cell_count = problem.cells.len();
        let mut last_slot: Vec<(u64, u32)> = vec![(0, NO_SLOT); cell_count];
        let cameras = problem
            .looks
            .iter()
            .map(|settings| {
                let looks: Vec<&[(usize, f64)]> = settings.iter().map(|l| l.cells.as_slice()).collect();
                CameraSlots::number(&looks, &mut last_slot)
            })
            .collect();
        SlotLayout { cameras }
    }

    /// The number of cameras and, per camera, of settings.
    pub fn settings(&self) -> Vec<usize> {
        self.cameras.iter().map(|c| c.runs.range.len()).collect()
    }
}

/// Which part of a [`SlotLayout`] a problem's looks are: problem camera i is the layout's camera
/// `cameras[i]`, and its setting a the layout's setting `settings[i][a]` (slew limits offer a subset).
#[derive(Clone, Debug)]
pub struct LayoutUse {
    pub layout: std::sync::Arc<SlotLayout>,
    pub cameras: Vec<usize>,
    pub settings: Vec<Vec<usize>>,
}

/// What a decision computes once: each target's prior factor, each look's gain per target it may see on
/// an empty set of looks, and per cell what its term needs of its existence, so that a gain needs fresh
/// work only for the targets that looks already chosen also see; a cell's information on its own is
/// computed the first time a gain needs it ([`SlotMemo::lone`]). A camera's settings that see exactly the
/// same (at zoom 1 every pan and tilt is the full frame) share one representative, whose values stand for
/// all of them (the same inputs, so the same bits); the per-look vectors are filled for representatives.
struct Prepared {
    /// `[camera][setting]`: the first setting of the camera whose look is identical to this one's.
    rep: Vec<Vec<usize>>,
    /// Per cell h(p_exist): no look can tell more about a cell than its existence's entropy.
    h_exist: Vec<f64>,
    /// Per cell p_exist·ln p_exist (0 at p_exist = 0), for [`cell_term`].
    p_log_p: Vec<f64>,
    /// Σ over cells of h(p_exist): what a look's cells' values sum in magnitude at the most, twice
    /// (for the rounding margin of [`Accumulator::gain_unless_below`]).
    h_total: f64,
    /// Per cell, its room and slope where no look covers it ([`room_and_slope`]).
    unseen_room_slope: Vec<(f64, f64)>,
    /// Whether gains may be bounded from above without computing them (the weights are not negative):
    /// the searches then skip settings whose bound shows they cannot be chosen.
    bounded: bool,
    /// Whether f is provably monotone submodular on the ground set of looks (no false alarms, so each
    /// cell's term is concave in Σ −ln(1 − p_d); the targets' exact expectation enumerates every camera, or
    /// the paper's objective, which is modular), so that Δ(x | S) ≤ Δ(x | S') for S' ⊆ S.
    submodular: bool,
    /// Below what a subtree of a target's detection subsets may be bounded rather than enumerated, nats
    /// (0: every subset enumerated; see [`crate::replay::information::expected_target_information_bounded`]);
    /// only for targets whose expectation folds looks in (more live looks than `exact_max_cameras`).
    tolerance_nats: f64,
    /// Whether the searches decide by intervals ([`GainInterval`]): the exact objective with non-negative
    /// weights, a target that more cameras may see than its expectation enumerates, and not the
    /// reference. Then a target whose expectation folds looks in has its gains bracketed, not
    /// enumerated, until a choice needs them.
    interval: bool,
    /// Whether this is [`greedy_reference_in`]'s search, which builds its sweeps and keys as it did
    /// before the searches decided by intervals (the benchmarks' reference).
    reference: bool,
    /// `[camera]`, row per setting (filled for representatives): the look's targets, whitened
    /// ([`LookTarget`]).
    look_targets: Vec<Ragged<LookTarget>>,
    /// Per whitened information number, the matrix (far fewer than the looks' targets: a camera sees a
    /// target with the same information at every pan and tilt of a zoom).
    whitened: Vec<Matrix4<f64>>,
    /// The cameras' slots: each camera's (cell, detection chance) pairs numbered once (the problem's
    /// layout, or one numbered for this decision), so that what a pair is worth on a set of looks is
    /// computed once however many of the camera's settings see the cell with that chance (with a virtual
    /// zoom the chance depends on the cell and the zoom only, not on pan and tilt); a setting's runs of
    /// slots let a gain read the pairs in order from the camera's compact table and
    /// [`Accumulator::upper_gain`] sum per-slot bounds through prefix sums.
    layout: std::sync::Arc<SlotLayout>,
    /// Per problem camera, its camera in `layout`.
    layout_cameras: Vec<usize>,
    /// Per problem camera and setting, its setting in `layout` (`None`: the same numbers).
    layout_settings: Option<Vec<Vec<usize>>>,
    /// `[camera]`: its slots' information on their own and what they add, as last computed in this
    /// decision.
    memos: Vec<std::cell::RefCell<SlotMemo>>,
    /// Per cell: its last `CELL_WAYS` states made by `Accumulator::add` in this decision, with their terms and
    /// numbers ([`CellWay`]).
    cell_term_memo: std::cell::RefCell<Vec<TermWays>>,
    /// The number the next new cell state gets: numbers go on from one decision to the next (kept in
    /// [`Scratch`]), so that a number names one cell's one state of one decision.
    next_state: std::cell::Cell<u64>,
    /// This decision's number of the state of a cell no look covers (`Accumulator::cell_ids`), under
    /// which the slots' memo keeps their information on their own.
    unseen: u64,
    /// Per (target, whitened information number): the last Σ_D w_D·½·ln|I + J_D + K| computed in this
    /// decision, with the target's looks it was computed on ([`Accumulator::target_gain`]).
    target_memo: std::cell::RefCell<FastMap<(usize, u32), (SensorKeys, f64)>>,
    /// Per (target, whitened information number, visibility bits): the last target term with that look
    /// computed in this decision where the expectation folds looks in, with the target's looks it was
    /// computed on ([`Accumulator::folded_target_gain`]).
    folded_memo: std::cell::RefCell<FoldedMemo>,
    /// Per (target, its looks): [`Accumulator::tangent`], computed in this decision.
    tangent_memo: std::cell::RefCell<FastMap<(usize, SensorKeys), Matrix4<f64>>>,
    /// Per (target, its looks, two or more): the target's term, computed in this decision.
    term_memo: std::cell::RefCell<FastMap<(usize, SensorKeys), Bounded>>,
    /// The buffer of [`SlotBounds`]' prefix sums (one camera's at a time).
    prefix: std::cell::RefCell<Vec<f64>>,
}

/// A look's target as the gains use it: the target, its visibility, the gain of that look on its own,
/// and the number of its whitened information Lᵀ J L (the same number for the same target and
/// information; `Prepared::whitened`). The searches read these, not the problem's looks.
#[derive(Clone, Copy)]
struct LookTarget {
    q: f64,
    lone: f64,
    id: u32,
    target: u32,
}

/// Per (target, information bits): the whitened information's lone information and number.
type WhitenedNumbers = FastMap<(usize, [u64; 16]), (f64, u32)>;

/// `Prepared::folded_memo`: per (target, whitened information number, visibility bits), the target's
/// looks and its term with that look.
type FoldedMemo = FastMap<(usize, u32, u64), (SensorKeys, f64)>;

/// A cell's last `CELL_WAYS` states in `Prepared::cell_term_memo`, newest first.
type TermWays = [CellWay; CELL_WAYS];

/// How many states of a cell `Prepared::cell_term_memo` keeps: the sweeps and the assessment make a
/// cell's states anew from other sets of cameras, and a state found again keeps its number (so that the
/// slots' memo knows its values).
const CELL_WAYS: usize = 4;

/// A cell state made by `Accumulator::add`: the bits of its Π (1 − p_d,c)·(1 − p_f), Σ ln(1 − p_d,c) and
/// Π (1 − p_f) (`u64::MAX`, a NaN, when none), which determine its term, with that term, ln(1 − p·D)
/// (without false alarms) and the state's number (`Accumulator::cell_ids`).
#[derive(Clone, Copy)]
struct CellWay {
    key: [u64; 3],
    term: f64,
    log_quiet: f64,
    id: u64,
}

impl CellWay {
    const NONE: CellWay = CellWay {
        key: [u64::MAX; 3],
        term: 0.0,
        log_quiet: 0.0,
        id: 0,
    };
}

/// A target's looks in the order added: per look its whitened information's number and the bits of its
/// visibility. They determine the target's subsets and term bit for bit (`Accumulator::add`).
type SensorKeys = smallvec::SmallVec<[(u32, u64); 8]>;

/// What one decision's preparation writes, kept by the caller for the next decision (cleared, not
/// freed, so that no decision pays for fresh pages): the decision's memos, the cells' entropies.
#[derive(Default)]
pub struct Scratch {
    memos: Vec<SlotMemo>,
    look_targets: Vec<Ragged<LookTarget>>,
    whitened_numbers: WhitenedNumbers,
    whitened: Vec<Matrix4<f64>>,
    cell_term_memo: Vec<TermWays>,
    next_state: u64,
    target_memo: FastMap<(usize, u32), (SensorKeys, f64)>,
    tangent_memo: FastMap<(usize, SensorKeys), Matrix4<f64>>,
    term_memo: FastMap<(usize, SensorKeys), Bounded>,
    folded_memo: FoldedMemo,
    prefix: Vec<f64>,
    h_exist: Vec<f64>,
    p_log_p: Vec<f64>,
    unseen_room_slope: Vec<(f64, f64)>,
}

impl Prepared {
    /// The buffers back into `scratch`, for the next decision.
    fn recycle(self, scratch: &mut Scratch) {
        scratch.memos = self.memos.into_iter().map(|m| m.into_inner()).collect();
        scratch.look_targets = self.look_targets;
        scratch.whitened = self.whitened;
        scratch.cell_term_memo = self.cell_term_memo.into_inner();
        scratch.next_state = self.next_state.get();
        scratch.target_memo = self.target_memo.into_inner();
        scratch.tangent_memo = self.tangent_memo.into_inner();
        scratch.term_memo = self.term_memo.into_inner();
        scratch.folded_memo = self.folded_memo.into_inner();
        scratch.prefix = self.prefix.into_inner();
        scratch.h_exist = self.h_exist;
        scratch.p_log_p = self.p_log_p;
        scratch.unseen_room_slope = self.unseen_room_slope;
    }

    /// Setting a of camera c's targets (a representative's).
    fn targets(&self, c: usize, a: usize) -> &[LookTarget] {
        self.look_targets[c].of(a)
    }

    /// A look's target's whitened information.
    fn information(&self, x: &LookTarget) -> &Matrix4<f64> {
        &self.whitened[x.id as usize]
    }

    /// A look's target as a sensor.
    fn sensor(&self, x: &LookTarget) -> Sensor {
        Sensor {
            q: x.q,
            information: *self.information(x),
        }
    }

    /// Problem camera c's slots.
    fn slots(&self, c: usize) -> &CameraSlots {
        &self.layout.cameras[self.layout_cameras[c]]
    }

    /// Setting a of camera c's runs of slots.
    fn runs(&self, c: usize, a: usize) -> &[(u32, u32)] {
        let a = self.layout_settings.as_ref().map_or(a, |s| s[c][a]);
        self.slots(c).runs.of(a)
    }

    fn new(problem: &Problem, scratch: &mut Scratch, mode: Mode) -> Result<Prepared, KalmanError> {
        let factors = problem
            .targets
            .iter()
            .map(prior_factor)
            .collect::<Result<Vec<_>, _>>()?;
        let (layout, layout_cameras, layout_settings) = match &problem.layout {
            Some(u) => {
                let identity = u.settings.iter().zip(&u.cameras).all(|(offered, &lc)| {
                    offered.len() == u.layout.cameras[lc].runs.range.len()
                        && offered.iter().enumerate().all(|(a, &la)| a == la)
                });
                (
                    u.layout.clone(),
                    u.cameras.clone(),
                    (!identity).then(|| u.settings.clone()),
                )
            }
            None => (
                std::sync::Arc::new(SlotLayout::of_problem(problem)),
                (0..problem.looks.len()).collect(),
                None,
            ),
        };
        // Two settings of a camera see the same cells exactly when they have the same runs of slots.
        let rep: Vec<Vec<usize>> = problem
            .looks
            .iter()
            .enumerate()
            .map(|(c, settings)| {
                let slots = &layout.cameras[layout_cameras[c]];
                let runs = |a: usize| slots.runs.of(layout_settings.as_ref().map_or(a, |s| s[c][a]));
                representatives(settings, |x, y| runs(x) == runs(y))
            })
            .collect();
        let is_rep = |c: usize, a: usize| rep[c][a] == a;
        // A camera sees a target with the same information at every pan and tilt of a zoom: each
        // distinct (target, information) is whitened, and its lone information computed, once.
        let cameras = problem.looks.len();
        let mut numbers = std::mem::take(&mut scratch.whitened_numbers);
        numbers.clear();
        let mut whitened = std::mem::take(&mut scratch.whitened);
        whitened.clear();
        let mut look_targets = std::mem::take(&mut scratch.look_targets);
        look_targets.resize_with(cameras, || Ragged {
            range: Vec::new(),
            values: Vec::new(),
        });
        look_targets.truncate(cameras);
        for (c, (settings, table)) in problem.looks.iter().zip(&mut look_targets).enumerate() {
            table.range.clear();
            table.values.clear();
            for (a, look) in settings.iter().enumerate() {
                let first = table.values.len() as u32;
                if is_rep(c, a) {
                    for l in &look.targets {
                        let key = (l.target, std::array::from_fn(|i| l.information.as_slice()[i].to_bits()));
                        let &mut (phi, id) = numbers.entry(key).or_insert_with(|| {
                            let k = whiten(&factors[l.target], &l.information);
                            whitened.push(k);
                            (whitened_information(&k), whitened.len() as u32 - 1)
                        });
                        let sensor = Sensor {
                            q: l.w,
                            information: whitened[id as usize],
                        };
                        let lone = lone_target_term(problem, &sensor, phi);
                        table.values.push(LookTarget {
                            q: l.w,
                            lone,
                            id,
                            target: l.target as u32,
                        });
                    }
                }
                table.range.push((first, table.values.len() as u32));
            }
        }
        scratch.whitened_numbers = numbers;
        let mut memos = std::mem::take(&mut scratch.memos);
        memos.resize_with(cameras, Default::default);
        memos.truncate(cameras);
        memos.iter_mut().for_each(|m| m.ready = false);
        let mut cell_term_memo = std::mem::take(&mut scratch.cell_term_memo);
        cell_term_memo.clear();
        cell_term_memo.resize(problem.cells.len(), [CellWay::NONE; CELL_WAYS]);
        let mut target_memo = std::mem::take(&mut scratch.target_memo);
        target_memo.clear();
        let mut tangent_memo = std::mem::take(&mut scratch.tangent_memo);
        tangent_memo.clear();
        let mut term_memo = std::mem::take(&mut scratch.term_memo);
        term_memo.clear();
        let mut folded_memo = std::mem::take(&mut scratch.folded_memo);
        folded_memo.clear();
        let mut h_exist = std::mem::take(&mut scratch.h_exist);
        h_exist.clear();
        h_exist.extend(problem.cells.iter().map(|&p| binary_entropy(p)));
        let mut p_log_p = std::mem::take(&mut scratch.p_log_p);
        p_log_p.clear();
        p_log_p.extend(problem.cells.iter().map(|&p| if p > 0.0 { p * p.ln() } else { 0.0 }));
        let unseen = scratch.next_state.max(1);
        let h_total = h_exist.iter().sum();
        let mut unseen_room_slope = std::mem::take(&mut scratch.unseen_room_slope);
        unseen_room_slope.clear();
        let pf = problem.false_alarm_per_cell;
        let cells = problem.cells.iter().zip(&h_exist).zip(&p_log_p);
        unseen_room_slope
            .extend(cells.map(|((&p, &h), &p_log_p)| room_and_slope(p, h, p_log_p, &CellState::UNSEEN, pf)));
        let weights = [problem.weight_targets, problem.weight_exploration];
        let bounded = weights.iter().all(|w| *w >= 0.0 && w.is_finite());
        // The reference counts every camera; the other searches the cameras that may see each target
        // (the same where there are no more cameras than the exact expectation enumerates).
        let folds = if mode.reference {
            problem.looks.len() > problem.exact_max_cameras
        } else {
            most_cameras_per_target(problem) > problem.exact_max_cameras
        };
        let submodular =
            bounded && problem.false_alarm_per_cell == 0.0 && (problem.objective == Objective::Paper || !folds);
        let interval = !mode.reference && bounded && folds && problem.objective == Objective::Exact;
        Ok(Prepared {
            h_exist,
            p_log_p,
            h_total,
            unseen_room_slope,
            rep,
            bounded,
            submodular,
            tolerance_nats: mode.tolerance_nats,
            interval,
            reference: mode.reference,
            look_targets,
            whitened,
            layout,
            layout_cameras,
            layout_settings,
            memos: memos.into_iter().map(std::cell::RefCell::new).collect(),
            cell_term_memo: std::cell::RefCell::new(cell_term_memo),
            next_state: std::cell::Cell::new(unseen + 1),
            unseen,
            target_memo: std::cell::RefCell::new(target_memo),
            tangent_memo: std::cell::RefCell::new(tangent_memo),
            term_memo: std::cell::RefCell::new(term_memo),
            folded_memo: std::cell::RefCell::new(folded_memo),
            prefix: std::cell::RefCell::new(std::mem::take(&mut scratch.prefix)),
        })
    }
}

/// Rows in one array: row `a` is `values[range[a].0..range[a].1]`.
#[derive(Clone)]
struct Ragged<T> {
    range: Vec<(u32, u32)>,
    values: Vec<T>,
}

impl<T> Ragged<T> {
    fn of(&self, a: usize) -> &[T] {
        let (start, end) = self.range[a];
        &self.values[start as usize..end as usize]
    }
}

/// No slot (the end of a cell's chain of slots).
const NO_SLOT: u32 = u32::MAX;

impl CameraSlots {
    /// Numbers one camera's (cell, detection chance) pairs, `looks[setting]` each setting's pairs. Each
    /// cell keeps a chain of its slots, newest first; the settings are visited in the order of their
    /// first cell's detection chance (a stable sort), so that settings that see with the same chances
    /// (with a virtual zoom, those of one zoom) come one after another and a cell's slot is mostly found
    /// at the head of its chain. The numbering changes no value: a slot's information is the same
    /// function of the same pair wherever it is numbered, and a setting's cells are read in its look's
    /// order. `last_slot` (per cell: its newest slot and that slot's chance's bits) is `(0, NO_SLOT)` for
    /// every cell on entry and on return.
    fn number(looks: &[&[(usize, f64)]], last_slot: &mut [(u64, u32)]) -> CameraSlots {
        let mut order: Vec<usize> = (0..looks.len()).filter(|&a| !looks[a].is_empty()).collect();
        order.sort_by_key(|&a| looks[a][0].1.to_bits());
        let mut range = vec![(0u32, 0u32); looks.len()];
        let mut runs: Vec<(u32, u32)> = Vec::new();
        // Per slot: its detection chance's bits and the cell's slot before it.
        let mut chain: Vec<(u64, u32)> = Vec::new();
        let mut cells: Vec<(usize, f64)> = Vec::new();
        let mut ascending = true;
        for &a in &order {
            let first_run = runs.len() as u32;
            let mut run = (NO_SLOT, NO_SLOT);
            let mut before = None;
            for &(k, pd) in looks[a] {
                ascending &= before.is_none_or(|b| b < k);
                before = Some(k);
                let bits = pd.to_bits();
                // The head's chance is kept beside it: most cells find their slot there.
                let (head_bits, head) = last_slot[k];
                let mut slot = head;
                if head != NO_SLOT && head_bits != bits {
                    slot = chain[head as usize].1;
                    while slot != NO_SLOT && chain[slot as usize].0 != bits {
                        slot = chain[slot as usize].1;
                    }
                }
                if slot == NO_SLOT {
                    slot = cells.len() as u32;
                    chain.push((bits, head));
                    last_slot[k] = (bits, slot);
                    cells.push((k, pd));
                }
                if run.1 == slot {
                    run.1 += 1;
                } else {
                    if run.0 != NO_SLOT {
                        runs.push(run);
                    }
                    run = (slot, slot + 1);
                }
            }
            runs.push(run);
            range[a] = (first_run, runs.len() as u32);
        }
        for &(k, _) in &cells {
            last_slot[k] = (0, NO_SLOT);
        }
        // Slots come mostly in runs of one chance: its logarithm is computed once per run.
        let mut last = (f64::NAN.to_bits(), f64::NAN);
        let log_miss = cells
            .iter()
            .map(|&(_, pd)| {
                if pd.to_bits() != last.0 {
                    last = (pd.to_bits(), (1.0 - pd).ln());
                }
                last.1
            })
            .collect();
        CameraSlots {
            runs: Ragged { range, values: runs },
            cell: cells.iter().map(|&(k, _)| k as u32).collect(),
            pd: cells.iter().map(|&(_, pd)| pd).collect(),
            log_miss,
            ascending,
        }
    }
}

/// Each setting's representative: the first setting whose look is bit for bit the same; `same_cells(x, y)`
/// tells whether settings x and y see the same cells with the same chances.
fn representatives(settings: &[Look], same_cells: impl Fn(usize, usize) -> bool) -> Vec<usize> {
    let key = |l: &Look| {
        (
            l.targets.len(),
            l.cells.len(),
            l.cells.first().map(|&(k, p)| (k, p.to_bits())),
            l.cells.last().map(|&(k, p)| (k, p.to_bits())),
            l.bonus_nats.to_bits(),
        )
    };
    let mut seen: FastMap<_, smallvec::SmallVec<[usize; 4]>> = FastMap::default();
    (0..settings.len())
        .map(|a| {
            let same = seen.entry(key(&settings[a])).or_default();
            match same
                .iter()
                .find(|&&r| same_look(&settings[r], &settings[a]) && same_cells(r, a))
            {
                Some(&r) => r,
                None => {
                    same.push(a);
                    a
                }
            }
        })
        .collect()
}

/// Whether two looks are bit for bit the same but for their cells (which [`representatives`] compares
/// through their runs of slots).
fn same_look(x: &Look, y: &Look) -> bool {
    let same_bits =
        |m: &Matrix4<f64>, n: &Matrix4<f64>| m.iter().zip(n.iter()).all(|(u, v)| u.to_bits() == v.to_bits());
    x.bonus_nats.to_bits() == y.bonus_nats.to_bits()
        && x.cells.len() == y.cells.len()
        && x.targets.len() == y.targets.len()
        && x.targets.iter().zip(&y.targets).all(|(a, b)| {
            a.target == b.target && a.w.to_bits() == b.w.to_bits() && same_bits(&a.information, &b.information)
        })
}

/// A target's term given its (whitened) looks so far and possibly one more. The paper's formula is
/// invariant under the whitening too (|I − w K H| is a similarity invariant), so both objectives take the
/// identity as the prior here.
///
/// With a tolerance, a target whose expectation folds looks in (more live looks than the exact expectation
/// enumerates) has its unlikely subsets bounded ([`expected_target_information_bounded`]): the value is
/// then at most `gap` above the enumerated one.
fn target_term(problem: &Problem, looks: &[Sensor], extra: Option<&Sensor>, tolerance_nats: f64) -> Bounded {
    let sensors: smallvec::SmallVec<[Sensor; 12]> = looks.iter().chain(extra).copied().collect();
    match problem.objective {
        Objective::Exact => {
            let folds = sensors.iter().filter(|s| s.q > 0.0).count() > problem.exact_max_cameras;
            let tolerance = if folds { tolerance_nats } else { 0.0 };
            expected_target_information_bounded(&sensors, problem.exact_max_cameras, tolerance)
        }
        Objective::Paper => Bounded {
            value: paper_target_information(&Matrix4::identity(), &sensors),
            gap: 0.0,
        },
    }
}

/// The most cameras that may see one target (a look of theirs has it with a visibility above 0).
fn most_cameras_per_target(problem: &Problem) -> usize {
    let mut cameras = vec![0usize; problem.targets.len()];
    let mut last = vec![usize::MAX; problem.targets.len()];
    for (c, settings) in problem.looks.iter().enumerate() {
        for l in settings.iter().flat_map(|look| &look.targets) {
            if l.w > 0.0 && last[l.target] != c {
                last[l.target] = c;
                cameras[l.target] += 1;
            }
        }
    }
    cameras.into_iter().max().unwrap_or(0)
}

/// `target_term(problem, &[], Some(s))` given φ = ½·ln|I + K| of the sensor's whitened information: with one
/// sensor the exact expectation is (1 − q)·0 + q·φ, summed in that order (so the same bits), or φ when
/// the sensor is certain.
fn lone_target_term(problem: &Problem, s: &Sensor, phi: f64) -> f64 {
    match problem.objective {
        Objective::Paper => target_term(problem, &[], Some(s), 0.0).value,
        Objective::Exact if problem.exact_max_cameras == 0 || s.q.is_nan() => {
            target_term(problem, &[], Some(s), 0.0).value
        }
        Objective::Exact if s.q <= 0.0 => 0.0,
        Objective::Exact if s.q >= 1.0 => phi,
        Objective::Exact => 0.0 + s.q * phi,
    }
}

/// [`crate::replay::information::cell_information_with_false_alarms`] with the entropies of the detection and false-alarm chances
/// given (the same expression, so the same bits).
fn cell_information_given(p_exist: f64, p_detect: f64, p_false: f64, h_detect: f64, h_false: f64) -> f64 {
    let d = p_exist * p_detect + (1.0 - p_exist) * p_false;
    (binary_entropy(d) - p_exist * h_detect - (1.0 - p_exist) * h_false).max(0.0)
}

/// A cell's term without false alarms (eq. (10)), given its existence p, p·ln p, and its looks' miss
/// chance m = Π (1 − p_d,c) with ln m = Σ ln(1 − p_d,c): with D = 1 − m,
/// I = h(p·D) − p·h(D) = −D·p·ln p − (1 − p·D)·ln(1 − p·D) + p·m·ln m (the two p·D·ln D cancel), one
/// logarithm where [`crate::replay::information::cell_information`] takes four.
fn cell_term(p: f64, p_log_p: f64, miss: f64, log_miss: f64) -> f64 {
    cell_term_and_log_quiet(p, p_log_p, miss, log_miss).0
}

/// [`cell_term`] and the logarithm it takes, ln(1 − p·D) (for [`cell_slope`]).
fn cell_term_and_log_quiet(p: f64, p_log_p: f64, miss: f64, log_miss: f64) -> (f64, f64) {
    let detect = 1.0 - miss;
    let quiet = 1.0 - p * detect;
    let log_quiet = quiet.ln();
    let quiet_log = if quiet > 0.0 { quiet * log_quiet } else { 0.0 };
    let miss_log = if miss > 0.0 { miss * log_miss } else { 0.0 };
    ((-detect * p_log_p - quiet_log + p * miss_log).max(0.0), log_quiet)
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

/// One camera's slots in this decision: each slot's information on its own, computed when first needed,
/// and what it was last found to add on some set of looks, with the number of its cell's state it was
/// computed at (`Accumulator::cell_ids`). A slot's gain on a covered cell is a function of the slot and of the
/// cell's state alone, so a value computed on any set of looks — another greedy round, another camera's
/// sweep, the assessment — holds wherever the cell's state has the same number, and is the same bits as
/// computing it again. Numbers are not reused across decisions, so a former decision's entries never
/// match and need no clearing.
#[derive(Default)]
struct SlotMemo {
    /// Per slot: the number of the cell state it was computed at (`u64::MAX`, no state's, when never)
    /// and the value: its information on its own at the decision's unseen state (`Prepared::unseen`),
    /// what it adds at a covered one.
    entries: Vec<(u64, f64)>,
    /// Per slot: its pair's information on its own (eq. (10) with false alarms), NaN until computed.
    lone: Vec<f64>,
    /// Whether the buffers are this decision's (a [`Scratch`]'s memo is a former decision's).
    ready: bool,
}

impl SlotMemo {
    /// Room for `slots` slots, no lone value known (on first use in a decision: the buffers are a former
    /// decision's when there was one; its entries' state numbers are not this decision's).
    fn ensure(&mut self, slots: usize) {
        if !self.ready {
            self.entries.resize(slots, (u64::MAX, f64::NAN));
            self.lone.clear();
            self.lone.resize(slots, f64::NAN);
            self.ready = true;
        }
    }
}

/// A cell's part of f(S): over the looks of S that cover it Π (1 − p_d,c)·(1 − p_f), Σ ln(1 − p_d,c) and
/// Π (1 − p_f), and its term.
#[derive(Clone, Copy, Debug)]
struct CellState {
    miss: f64,
    log_miss: f64,
    /// Without false alarms: ln(1 − p·D) at the cell's term.
    log_quiet: f64,
    quiet: f64,
    term: f64,
}

impl CellState {
    const UNSEEN: CellState = CellState {
        miss: 1.0,
        log_miss: 0.0,
        log_quiet: 0.0,
        quiet: 1.0,
        term: 0.0,
    };

    /// The state after one more look of detection chance `pd`, ln(1 − pd) = `log_miss`, that may also raise
    /// a false alarm with chance `pf`; its term is left to be computed.
    fn after(&self, pd: f64, log_miss: f64, pf: f64) -> CellState {
        CellState {
            miss: self.miss * (1.0 - pd) * (1.0 - pf),
            log_miss: self.log_miss + log_miss,
            log_quiet: self.log_quiet,
            quiet: self.quiet * (1.0 - pf),
            term: self.term,
        }
    }
}

impl Prepared {
    /// Cell k's term at `state`: [`cell_term`] without false alarms, else eq. (10) with false alarms
    /// (`entropies` remember the last detection and false-alarm chances' entropies).
    fn term(&self, problem: &Problem, k: usize, state: &CellState, entropies: &mut [EntropyMemo; 2]) -> f64 {
        let p = problem.cells[k];
        if problem.false_alarm_per_cell == 0.0 {
            return cell_term(p, self.p_log_p[k], state.miss, state.log_miss);
        }
        let (detect, false_alarm) = (1.0 - state.miss, 1.0 - state.quiet);
        let [h_detect, h_false] = entropies;
        cell_information_given(p, detect, false_alarm, h_detect.get(detect), h_false.get(false_alarm))
    }

    /// Camera c's slot's information on its own (its cell's term after that one look), from `lone` (the
    /// camera's [`SlotMemo::lone`]) or computed into it.
    fn lone(&self, problem: &Problem, c: usize, slot: usize, lone: &mut [f64], e: &mut [EntropyMemo; 2]) -> f64 {
        let known = lone[slot];
        if !known.is_nan() {
            return known;
        }
        let slots = self.slots(c);
        let (k, pd) = (slots.cell[slot] as usize, slots.pd[slot]);
        let state = CellState::UNSEEN.after(pd, slots.log_miss[slot], problem.false_alarm_per_cell);
        let value = self.term(problem, k, &state, e);
        lone[slot] = value;
        value
    }

    /// Camera c's memo, ready for this decision.
    fn memo(&self, c: usize) -> std::cell::RefMut<'_, SlotMemo> {
        let mut memo = self.memos[c].borrow_mut();
        memo.ensure(self.slots(c).cell.len());
        memo
    }
}

/// Per cell, for [`Accumulator::upper_gain`]: h(p_exist) minus its current term, and the slope of its term
/// in x = Σ −ln(1 − p_d) (0 where nothing covers it, or with false alarms).
struct Bounds {
    /// With false alarms, per cell: (room, 0), a room of NaN where nothing covers it. Without, empty:
    /// the accumulator's `room_slope` are the cells' bounds (a cell nothing covers has the room h(p)
    /// and the slope −p·ln p of eq. (10) at x = 0).
    cells: Vec<(f64, f64)>,
    /// Per target, where its exact expectation enumerates the subsets D of its looks that detect and a
    /// look sees it: Σ_D w_D (I + J_D)⁻¹ ([`Accumulator::tangent`]).
    tangents: Vec<Option<Matrix4<f64>>>,
    /// At least Σ over covered cells of h(p_exist) + |term|: the magnitude of what a gain's cell part
    /// sums, for the rounding margin (without false alarms 2·Σ h(p_exist), which needs no pass).
    scale: f64,
}

/// The weight below which a subset of detecting looks enters [`Accumulator::tangent`] as its weight times
/// the identity.
const TANGENT_UNLIKELY: f64 = 1e-9;

/// One camera's per-slot bounds on one set of looks ([`Accumulator::slot_bounds`]): `prefix[s]` is the
/// sum of the bounds of slots `0..s`, so that a run of slots sums in one subtraction; a margin per run for
/// the prefix sums' rounding. The prefix sums are the decision's one buffer (`Prepared::prefix`), borrowed.
struct SlotBounds<'a> {
    prefix: std::cell::RefMut<'a, Vec<f64>>,
    rounding_per_run: f64,
}

/// dI/dx of eq. (10) without false alarms at existence p and miss chance m = 1 − D = e^(−x):
/// I = h(p·D) − p·h(D), dI/dD = p·ln((1 − p·D) / (p·(1 − D))), dx = dD / (1 − D), so
/// dI/dx = m·p·ln((1 − p + p·m) / (p·m)). It falls as x grows (I is concave in x), so
/// I(x + δ) − I(x) ≤ δ·dI/dx. Given p·ln p, ln m and ln(1 − p + p·m) (which the cell's term took), it is
/// m·(p·ln(1 − p + p·m) − p·ln p − p·ln m), with no logarithm of its own.
fn cell_slope(p: f64, p_log_p: f64, m: f64, log_miss: f64, log_quiet: f64) -> f64 {
    if p <= 0.0 || p >= 1.0 || p * m <= 0.0 {
        return 0.0;
    }
    m * (p * log_quiet - p_log_p - p * log_miss)
}

/// A cell's room at `state` (h(p_exist) = `h` minus its term: no look adds more) and, without false alarms
/// (`pf` = 0), the slope of its term in x = Σ −ln(1 − p_d) ([`cell_slope`]; 0 with false alarms).
fn room_and_slope(p: f64, h: f64, p_log_p: f64, state: &CellState, pf: f64) -> (f64, f64) {
    let room = h - state.term;
    if pf != 0.0 {
        return (room, 0.0);
    }
    (
        room,
        cell_slope(p, p_log_p, state.miss, state.log_miss, state.log_quiet),
    )
}

/// [`Accumulator::refold`]'s buffers, kept for the decision: per cell 0 (not refolded), 1 (refolded, no
/// look yet) or 2 (refolded, a look added), the cells refolded, and per target whether it is refolded
/// (all zero and false between calls).
#[derive(Default)]
struct RefoldMarks {
    cell: Vec<u8>,
    cells: Vec<u32>,
    target: Vec<bool>,
}

/// A target's subsets of detecting looks: each with its probability and summed whitened information.
type Subsets = Vec<(f64, Matrix4<f64>)>;

/// f(S) kept incrementally: per target its possible observations and current term, per cell
/// Π (1 − p_d,c), Π (1 − p_f), whether a look covers it, and its current term, and the rewards.
struct Accumulator<'a> {
    problem: &'a Problem,
    prep: &'a Prepared,
    sensors: Vec<Vec<Sensor>>,
    /// Per target, its looks' keys in the order added (what `sensors` holds, named).
    sensor_keys: Vec<SensorKeys>,
    /// Per target, Σ K over its looks that may see it (q > 0): no expectation over which of them detect
    /// exceeds ½·ln|I + Σ K|.
    all_information: Vec<Matrix4<f64>>,
    /// Per target, Σ q·K over its looks (q at most 1): the mean information, whose ½·ln|I + ·| bounds its
    /// expectation from above (Jensen).
    mean_information: Vec<Matrix4<f64>>,
    /// Per target, while its exact expectation enumerates every subset of its looks with room for one
    /// more (the exact objective, fewer live looks than `exact_max_cameras`): each subset D of the looks
    /// that detect with its probability and Σ_{c∈D} K_c, so that one more look x costs one determinant
    /// per subset, E[I(S ∪ x)] = q_x·Σ_D w_D·I(D ∪ x) + (1 − q_x)·E[I(S)].
    subsets: Vec<Option<Subsets>>,
    target_terms: Vec<f64>,
    /// Per target, how far its term may lie above the enumerated expectation (0 unless bounded).
    target_gaps: Vec<f64>,
    cells: Vec<CellState>,
    /// Per cell, its state's number ([`CellWay`]; two states of a cell with the same number are the
    /// same bits), or `Prepared::unseen` while no look covers it: apart from `cells`, so that a gain's
    /// pass over its cells reads 8 bytes per cell where the memo knows the cell's value.
    cell_ids: Vec<u64>,
    /// Per cell, its room and slope at its state ([`room_and_slope`]).
    room_slope: Vec<(f64, f64)>,
    bonus: f64,
    /// Whether `add` leaves the targets' terms to [`Accumulator::settle_terms`]: a sweep adds the other
    /// cameras one by one and reads only the terms on all of them.
    defer_terms: bool,
    /// The targets whose terms wait for [`Accumulator::settle_terms`], each once.
    unsettled: Vec<u32>,
}

/// A copy that reuses the target's buffers (`clone_from`): the branch and bound copies a node into a
/// spare one for each child, and the per-cell vectors are most of a node. Both list every field: a new
/// field goes into both.
impl Clone for Accumulator<'_> {
    fn clone(&self) -> Self {
        Accumulator {
            problem: self.problem,
            prep: self.prep,
            sensors: self.sensors.clone(),
            sensor_keys: self.sensor_keys.clone(),
            all_information: self.all_information.clone(),
            mean_information: self.mean_information.clone(),
            subsets: self.subsets.clone(),
            target_terms: self.target_terms.clone(),
            target_gaps: self.target_gaps.clone(),
            cells: self.cells.clone(),
            cell_ids: self.cell_ids.clone(),
            room_slope: self.room_slope.clone(),
            bonus: self.bonus,
            defer_terms: self.defer_terms,
            unsettled: self.unsettled.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.problem = source.problem;
        self.prep = source.prep;
        self.sensors.clone_from(&source.sensors);
        self.sensor_keys.clone_from(&source.sensor_keys);
        self.all_information.clone_from(&source.all_information);
        self.mean_information.clone_from(&source.mean_information);
        self.subsets.clone_from(&source.subsets);
        self.target_terms.clone_from(&source.target_terms);
        self.target_gaps.clone_from(&source.target_gaps);
        self.cells.clone_from(&source.cells);
        self.cell_ids.clone_from(&source.cell_ids);
        self.room_slope.clone_from(&source.room_slope);
        self.bonus = source.bonus;
        self.defer_terms = source.defer_terms;
        self.unsettled.clone_from(&source.unsettled);
    }
}

impl<'a> Accumulator<'a> {
    fn new(problem: &'a Problem, prep: &'a Prepared) -> Self {
        Accumulator {
            problem,
            prep,
            sensors: vec![Vec::new(); problem.targets.len()],
            sensor_keys: vec![SensorKeys::new(); problem.targets.len()],
            all_information: vec![Matrix4::zeros(); problem.targets.len()],
            mean_information: vec![Matrix4::zeros(); problem.targets.len()],
            subsets: vec![
                (problem.objective == Objective::Exact).then(|| vec![(1.0, Matrix4::zeros())]);
                problem.targets.len()
            ],
            target_terms: vec![0.0; problem.targets.len()],
            target_gaps: vec![0.0; problem.targets.len()],
            cells: vec![CellState::UNSEEN; problem.cells.len()],
            cell_ids: vec![prep.unseen; problem.cells.len()],
            room_slope: prep.unseen_room_slope.clone(),
            bonus: 0.0,
            defer_terms: false,
            unsettled: Vec::new(),
        }
    }

    /// The terms `add` left while `defer_terms` ([`Accumulator::defer_terms`]), computed as `add` computes
    /// them (the same function of the same looks, through the same memo): each target's term on all its
    /// looks, not on each of their prefixes.
    fn settle_terms(&mut self) {
        for t in std::mem::take(&mut self.unsettled) {
            let t = t as usize;
            let (last, before) = self.sensors[t].split_last().expect("an unsettled target has a look");
            let mut memo = self.prep.term_memo.borrow_mut();
            let key = (t, self.sensor_keys[t].clone());
            let term = *memo
                .entry(key)
                .or_insert_with(|| target_term(self.problem, before, Some(last), self.prep.tolerance_nats));
            self.target_terms[t] = term.value;
            self.target_gaps[t] = term.gap;
        }
    }

    /// Δ((c, a) | S), split into its terms: the look's gains on its own, corrected where S already sees
    /// the same targets or cells.
    fn gain(&self, c: usize, a: usize) -> Terms {
        self.gain_with(c, a, false)
    }

    /// [`Accumulator::gain`], with what camera c's slots add recalled from and kept in the decision's
    /// memo ([`SlotMemo`]) when `memoize`.
    fn gain_with(&self, c: usize, a: usize, memoize: bool) -> Terms {
        let a = self.prep.rep[c][a];
        Terms {
            targets_nats: self.targets_gain(c, a, memoize),
            exploration_nats: if memoize {
                self.exploration_gain::<true>(c, a)
            } else {
                self.exploration_gain::<false>(c, a)
            },
            bonus_nats: self.problem.looks[c][a].bonus_nats,
        }
    }

    /// `problem.total(self.gain_with(c, a, true))`, unless a bound on it shows it is below `beat`: then
    /// `Err` with that bound. The bound takes the values of the look's slots that the memo knows as they
    /// are and bounds the others as [`Accumulator::slot_bounds`] does, from the cell's state, with no
    /// logarithm; it takes the targets' gain as it is, but for a target whose lone gain bounds its gain
    /// and is negligible beside `beat` (that lone gain). Where it rules the look out, what the memo does
    /// not know is not computed.
    fn gain_unless_below(&self, c: usize, a: usize, beat: f64) -> Result<f64, f64> {
        let (problem, prep) = (self.problem, self.prep);
        let a = prep.rep[c][a];
        let bonus = problem.looks[c][a].bonus_nats;
        // With false alarms a cell's term is not concave in x and its gain not bounded by its lone value:
        // the room alone bounds it.
        let no_false_alarms = problem.false_alarm_per_cell == 0.0;
        let least = |x: f64, y: f64| if x < y { x } else { y };
        let slots = prep.slots(c);
        let memo = prep.memo(c);
        let mut exploration = 0.0f64;
        for &(first, end) in prep.runs(c, a) {
            let run = first as usize..end as usize;
            let cells = slots.cell[run.clone()].iter().zip(&memo.entries[run.clone()]);
            for ((&k, entry), (&log_miss, &lone)) in cells.zip(slots.log_miss[run.clone()].iter().zip(&memo.lone[run]))
            {
                let k = k as usize;
                if entry.0 == self.cell_ids[k] {
                    exploration += entry.1;
                    continue;
                }
                let (room, slope) = self.room_slope[k];
                exploration += if no_false_alarms {
                    least(lone, least(-log_miss * slope, room))
                } else {
                    room
                };
            }
        }
        drop(memo);
        // Both sums are within a relative 10⁻¹⁰ of their exact values (fewer than 10⁶ terms); a slot's
        // computed value is within rounding of its term with the look minus its term without, each
        // at most h(p_exist) (the look sees each cell once); a target's gain within rounding of its
        // terms with and without the look.
        let below = |targets: f64, target_scale: f64| {
            let upper = problem.weight_targets * targets + problem.weight_exploration * exploration + bonus;
            let margin = 1e-9
                * (1.0
                    + problem.weight_targets * target_scale
                    + problem.weight_exploration * 2.0 * prep.h_total
                    + bonus.abs());
            (upper + margin < beat).then_some(upper + margin)
        };
        // A target whose gain its lone gain bounds (its term is submodular, or modular) and whose lone
        // gain is negligible beside `beat` enters the bound as that; the targets' exact sum is taken
        // where the bound does not rule the look out.
        let negligible = if beat.is_finite() {
            1e-7 * (1.0 + beat.abs())
        } else {
            -1.0
        };
        let (mut targets, mut target_scale, mut bounded) = (0.0, 0.0, false);
        for x in prep.targets(c, a) {
            let t = x.target as usize;
            let g = if x.lone <= negligible && self.lone_bounds_gain(t) {
                bounded = true;
                x.lone
            } else {
                self.target_part(x, true)
            };
            targets += g;
            target_scale += g.abs() + self.target_terms[t].abs();
        }
        if let Some(bound) = below(targets, target_scale) {
            return Err(bound);
        }
        if bounded {
            targets = self.targets_gain(c, a, true);
        }
        Ok(problem.total(Terms {
            targets_nats: targets,
            exploration_nats: self.exploration_gain::<true>(c, a),
            bonus_nats: bonus,
        }))
    }

    /// Δ((c, a) | S) weighted, as an interval that holds it ([`GainInterval`]): the exploration, the
    /// rewards and every target part as [`Accumulator::gain_with`] computes them, but for a target whose
    /// expectation folds looks in and whose term with the look the memo does not know: that target's
    /// term with the look is bracketed at its looks' mean ([`Accumulator::mean_bracket`]), not enumerated. Where
    /// nothing is bracketed the interval is the gain, the same bits as `gain_with(c, a, true)`.
    fn gain_interval(&self, c: usize, a: usize) -> GainInterval {
        let (problem, prep) = (self.problem, self.prep);
        let a = prep.rep[c][a];
        let bonus = problem.looks[c][a].bonus_nats;
        let exploration = self.exploration_gain::<true>(c, a);
        let mut parts = Vec::new();
        let (mut exact, mut lower, mut upper, mut scale) = (0.0, 0.0, 0.0, 0.0);
        let mut bracketed = false;
        for x in prep.targets(c, a) {
            let t = x.target as usize;
            let current = self.target_terms[t];
            let known = match &self.subsets[t] {
                _ if self.sensors[t].is_empty() => Some(self.target_part(x, true)),
                // Few subsets cost less than a bracket; a look that cannot see adds 0.
                Some(subsets) if subsets.len() < ENUMERATED_BRACKETED || x.q <= 0.0 || self.enumerated_known(t, x) => {
                    Some(self.target_part(x, true))
                }
                Some(_) => None,
                None => self.folded_known(t, x).map(|with| with - current),
            };
            match known {
                Some(v) => {
                    parts.push(DeferredPart::Exact(v));
                    exact += v;
                    lower += v;
                    upper += v;
                    scale += v.abs() + current.abs();
                }
                None => {
                    let looks = self.sensors[t].len() as u32;
                    let enumerated = self.subsets[t].is_some();
                    let (l, u) = self.mean_bracket(t, x, current, enumerated);
                    parts.push(DeferredPart::Folded {
                        target: x.target,
                        looks,
                        look: *x,
                        current,
                        bracket: (l, u),
                        enumerated,
                        at_mean: true,
                    });
                    lower += l - current;
                    upper += u - current;
                    scale += u.abs() + current.abs();
                    bracketed = true;
                }
            }
        }
        if !bracketed {
            let g = problem.total(Terms {
                targets_nats: exact,
                exploration_nats: exploration,
                bonus_nats: bonus,
            });
            return GainInterval {
                lo: g,
                hi: g,
                exact: Some(g),
                parts,
                exploration,
                bonus,
                depth: 0,
            };
        }
        let total = |targets: f64| {
            problem.total(Terms {
                targets_nats: targets,
                exploration_nats: exploration,
                bonus_nats: bonus,
            })
        };
        // The enumeration and the bracket each round within 10⁻¹² of the magnitudes they sum; the
        // margin is wider, so that the interval holds the computed gain, not only the exact one.
        let margin = 1e-9
            * (1.0
                + problem.weight_targets * scale
                + problem.weight_exploration * (exploration.abs() + 2.0 * prep.h_total)
                + bonus.abs());
        GainInterval {
            lo: total(lower) - margin,
            hi: total(upper) + margin,
            exact: None,
            parts,
            exploration,
            bonus,
            depth: 0,
        }
    }

    /// `interval` with its bracketed targets split one level deeper on their first detections
    /// ([`crate::replay::information::conditioned_bracket`]), on the looks each had when it was taken.
    fn deepen(&self, interval: &mut GainInterval) {
        interval.depth += 1;
        let depth = interval.depth;
        for part in &mut interval.parts {
            // An enumerated target's bracket stays: split twice it costs about what its subsets do.
            if let DeferredPart::Folded {
                target,
                looks,
                look,
                current,
                bracket,
                enumerated: false,
                at_mean,
            } = part
            {
                let (l, u) = self.part_bracket(*target, *looks, look, *current, false, depth);
                *bracket = (bracket.0.max(l), bracket.1.min(u));
                *at_mean = false;
            }
        }
        self.tighten(interval);
    }

    /// The bracket of target t's term with look x on its present looks, at their mean information
    /// ([`added_look_bracket`]: two determinants, three where the expectation folds looks in), as
    /// [`Accumulator::part_bracket`]'s: with a tolerance the term without x lies up to its gap above the
    /// enumerated one, and a folded term with it up to the tolerance (an enumerated one sums its subsets).
    fn mean_bracket(&self, t: usize, x: &LookTarget, current: f64, enumerated: bool) -> (f64, f64) {
        let s = self.prep.sensor(x);
        let (lower, upper) = added_look_bracket(&self.mean_information[t], current, &s, enumerated);
        let raise = if enumerated { 0.0 } else { self.prep.tolerance_nats };
        (lower - self.target_gaps[t], upper + raise)
    }

    /// The bracket of a target's term with look x, on its first `looks` looks and with the term `current`
    /// they had, split `depth` levels on the first detections: where its expectation folds looks in, the
    /// term ([`expected_target_information_bracket`], raised by the tolerance: a bounded term lies up to
    /// it above the exact one the bracket holds); where it is `enumerated` over its subsets D, the term as
    /// [`Accumulator::target_gain`] adds to it, q·with + (1 − q)·current with with = Σ_D w_D·g(J_D + K_x)
    /// (with itself where q ≥ 1), with bracketed as the expectation over those looks with x certain. So
    /// the part, that term minus `current`, lies in the bracket minus `current` either way.
    fn part_bracket(
        &self,
        target: u32,
        looks: u32,
        x: &LookTarget,
        current: f64,
        enumerated: bool,
        depth: usize,
    ) -> (f64, f64) {
        let (prep, max) = (self.prep, self.problem.exact_max_cameras);
        let before = &self.sensors[target as usize][..looks as usize];
        let mut look = prep.sensor(x);
        if !enumerated {
            let sensors: smallvec::SmallVec<[Sensor; 12]> = before.iter().copied().chain([look]).collect();
            let (l, u) = expected_target_information_bracket(&sensors, max, depth);
            return (l, u + prep.tolerance_nats);
        }
        let q = look.q;
        look.q = 1.0;
        let sensors: smallvec::SmallVec<[Sensor; 12]> = before.iter().copied().chain([look]).collect();
        let (l, u) = expected_target_information_bracket(&sensors, max, depth);
        if q >= 1.0 {
            (l, u)
        } else {
            (q * l + (1.0 - q) * current, q * u + (1.0 - q) * current)
        }
    }

    /// Whether the decision's memo knows target t's sum over its subsets with look x on its present looks
    /// ([`Accumulator::target_gain`]'s memo).
    fn enumerated_known(&self, t: usize, x: &LookTarget) -> bool {
        let memo = self.prep.target_memo.borrow();
        matches!(memo.get(&(t, x.id)), Some((keys, _)) if *keys == self.sensor_keys[t])
    }

    /// `interval`'s ends made the narrower of what they are and what its parts now give: the exact parts
    /// as they are, each bracketed target at its bracket.
    fn tighten(&self, interval: &mut GainInterval) {
        let problem = self.problem;
        let (mut lower, mut upper, mut scale) = (0.0, 0.0, 0.0);
        for part in &interval.parts {
            match *part {
                DeferredPart::Exact(v) => {
                    lower += v;
                    upper += v;
                    scale += v.abs();
                }
                DeferredPart::Folded {
                    current,
                    bracket: (l, u),
                    ..
                } => {
                    lower += l - current;
                    upper += u - current;
                    scale += u.abs() + 2.0 * current.abs();
                }
            }
        }
        let total = |targets: f64| {
            problem.total(Terms {
                targets_nats: targets,
                exploration_nats: interval.exploration,
                bonus_nats: interval.bonus,
            })
        };
        let margin = 1e-9
            * (1.0
                + problem.weight_targets * scale
                + problem.weight_exploration * (interval.exploration.abs() + 2.0 * self.prep.h_total)
                + interval.bonus.abs());
        // Each bracket holds the gain: the narrower ends of the two.
        interval.lo = interval.lo.max(total(lower) - margin);
        interval.hi = interval.hi.min(total(upper) + margin);
    }

    /// A bracketed target's part of a gain, computed as [`Accumulator::resolve`] computes it: its term
    /// with the look on the looks it had when the interval was taken, minus its term then.
    fn folded_part(&self, target: u32, looks: u32, look: &LookTarget, current: f64, enumerated: bool) -> f64 {
        let t = target as usize;
        let extra = self.prep.sensor(look);
        if enumerated {
            if looks as usize == self.sensors[t].len() {
                return self.target_part(look, true);
            }
            // The subsets of the looks it had, made again as `add_target` made them (the same bits), in a
            // buffer of the most they may number (up to 2^12; beyond, it grows).
            let before = &self.sensors[t][..looks as usize];
            let uncertain = before.iter().filter(|s| s.q > 0.0 && s.q < 1.0).count();
            let mut subsets: Subsets = Vec::with_capacity(1 << uncertain.min(12));
            subsets.push((1.0, Matrix4::zeros()));
            for s in before {
                add_to_subsets(&mut subsets, s);
            }
            return enumerated_gain(subsets_sum(&subsets, &extra), current, &extra);
        }
        if looks as usize == self.sensors[t].len() {
            // The target's looks are those it had: its term then is its term now.
            self.folded_target_gain(t, &extra, Some(look.id))
        } else {
            let before = &self.sensors[t][..looks as usize];
            target_term(self.problem, before, Some(&extra), self.prep.tolerance_nats).value - current
        }
    }

    /// Target t's term with look x where its expectation folds looks in, when the decision's memo knows
    /// it on the target's present looks ([`Accumulator::folded_target_gain`]'s memo).
    fn folded_known(&self, t: usize, x: &LookTarget) -> Option<f64> {
        let memo = self.prep.folded_memo.borrow();
        match memo.get(&(t, x.id, x.q.to_bits())) {
            Some((keys, value)) if *keys == self.sensor_keys[t] => Some(*value),
            _ => None,
        }
    }

    /// The gain an interval holds, computed as [`Accumulator::gain_with`] computed it on the set of looks
    /// the interval was taken on: each bracketed target's term enumerated on the looks it had then (the
    /// first `looks` of its looks now; the greedy only adds looks), the parts summed in the same order.
    fn resolve(&self, interval: &GainInterval) -> f64 {
        if let Some(g) = interval.exact {
            return g;
        }
        let mut targets = 0.0;
        for part in &interval.parts {
            targets += match *part {
                DeferredPart::Exact(v) => v,
                DeferredPart::Folded {
                    target,
                    looks,
                    look,
                    current,
                    enumerated,
                    ..
                } => self.folded_part(target, looks, &look, current, enumerated),
            };
        }
        self.problem.total(Terms {
            targets_nats: targets,
            exploration_nats: interval.exploration,
            bonus_nats: interval.bonus,
        })
    }

    /// The targets' part of the gain of representative look a of camera c, the sums over their subsets
    /// recalled from and kept in the decision's memo when `memoize`.
    fn targets_gain(&self, c: usize, a: usize, memoize: bool) -> f64 {
        let mut gain = 0.0;
        for x in self.prep.targets(c, a) {
            gain += self.target_part(x, memoize);
        }
        gain
    }

    /// The gain of the look's target x.
    fn target_part(&self, x: &LookTarget, memoize: bool) -> f64 {
        let (t, id) = (x.target as usize, memoize.then_some(x.id));
        if self.sensors[t].is_empty() {
            x.lone
        } else if let Some(subsets) = &self.subsets[t] {
            self.target_gain(t, subsets, &self.prep.sensor(x), id)
        } else {
            self.folded_target_gain(t, &self.prep.sensor(x), id)
        }
    }

    /// Whether target t's lone gain from a look bounds its gain on this set of looks: its term is
    /// submodular where the exact expectation enumerates its looks, and modular for the paper's objective.
    fn lone_bounds_gain(&self, t: usize) -> bool {
        self.problem.objective == Objective::Paper || self.subsets[t].is_some()
    }

    /// The exploration part of the gain of representative look a of camera c, what its slots add
    /// recalled from and kept in the camera's memo when `MEMOIZE`.
    fn exploration_gain<const MEMOIZE: bool>(&self, c: usize, a: usize) -> f64 {
        let (problem, prep) = (self.problem, self.prep);
        let pf = problem.false_alarm_per_cell;
        let slots = prep.slots(c);
        let mut memo = prep.memo(c);
        let SlotMemo { entries, lone, .. } = &mut *memo;
        let mut entropies = [EntropyMemo::new(), EntropyMemo::new()];
        // The sum lives in a register: each addition waits only for the one before.
        let mut exploration = 0.0;
        // The look's cells in order are its runs of slots in order, each slot's pair read from the
        // camera's compact table rather than from the look. A cell no look of S covers adds its lone
        // information; a covered one its term with the look minus its term without. Where the memo
        // knows the slot's value at the cell's state, that is one comparison.
        for &(first, end) in prep.runs(c, a) {
            let run = first as usize..end as usize;
            for (slot, (&k, entry)) in run.clone().zip(slots.cell[run.clone()].iter().zip(&mut entries[run])) {
                let id = self.cell_ids[k as usize];
                if MEMOIZE && entry.0 == id {
                    exploration += entry.1;
                    continue;
                }
                let more = if id == prep.unseen {
                    prep.lone(problem, c, slot, lone, &mut entropies)
                } else {
                    let cell = &self.cells[k as usize];
                    let after = cell.after(slots.pd[slot], slots.log_miss[slot], pf);
                    prep.term(problem, k as usize, &after, &mut entropies) - cell.term
                };
                if MEMOIZE {
                    *entry = (id, more);
                }
                exploration += more;
            }
        }
        exploration
    }

    /// What bounds every look's gain on this set of looks ([`Accumulator::upper_gain`]): per covered cell
    /// how far its term is from the entropy of its existence and, without false alarms, the slope of its
    /// term in x = Σ −ln(1 − p_d) (eq. (10) is concave in x, so one more look adds at most its −ln(1 − p_d)
    /// times the slope).
    fn bounds(&self) -> Bounds {
        let (mut cells, mut scale) = (Vec::new(), 2.0 * self.prep.h_total);
        if self.problem.false_alarm_per_cell != 0.0 {
            cells = vec![(f64::NAN, 0.0); self.problem.cells.len()];
            scale = 0.0;
            for (k, (cell, &id)) in self.cells.iter().zip(&self.cell_ids).enumerate() {
                if id != self.prep.unseen {
                    cells[k] = self.room_slope[k];
                    scale += self.prep.h_exist[k] + cell.term.abs();
                }
            }
        }
        let tangents = (0..self.problem.targets.len()).map(|t| self.tangent(t)).collect();
        Bounds { cells, tangents, scale }
    }

    /// Σ_D w_D (I + J_D)⁻¹ over target t's subsets of detecting looks, where they are enumerated and some
    /// look sees it (recalled from the decision's memo when the target has the same looks). A look of
    /// whitened information K adds q·Σ_D w_D ½·ln|I + (I + J_D)⁻¹K| to the target's term, and
    /// ln|I + A| ≤ tr A for A ⪰ 0, so it adds at most q·½·tr(that sum times K).
    fn tangent(&self, t: usize) -> Option<Matrix4<f64>> {
        let subsets = self.subsets[t].as_ref()?;
        if self.sensors[t].is_empty() || self.problem.objective == Objective::Paper {
            return None;
        }
        let key = (t, self.sensor_keys[t].clone());
        let mut memo = self.prep.tangent_memo.borrow_mut();
        if let Some(m) = memo.get(&key) {
            return Some(*m);
        }
        // (I + J)⁻¹ ⪯ I: a subset too unlikely to matter adds its weight times I, a bound no smaller
        // than its term and with no inverse to take.
        let mut sum = Matrix4::zeros();
        let mut unlikely = 0.0;
        for (w, j) in subsets {
            if *w < TANGENT_UNLIKELY {
                unlikely += w;
            } else {
                sum += (Matrix4::identity() + j).cholesky()?.inverse() * *w;
            }
        }
        sum += Matrix4::identity() * unlikely;
        memo.insert(key, sum);
        Some(sum)
    }

    /// Camera c's per-slot bounds on this set of looks, summed (see [`Accumulator::upper_gain`]).
    fn slot_bounds(&self, bounds: &Bounds, c: usize) -> SlotBounds<'a> {
        let (problem, prep) = (self.problem, self.prep);
        let no_false_alarms = problem.false_alarm_per_cell == 0.0;
        let slots = prep.slots(c);
        let mut memo = prep.memo(c);
        let mut entropies = [EntropyMemo::new(), EntropyMemo::new()];
        let n = slots.cell.len();
        let mut prefix = prep.prefix.borrow_mut();
        // Every sum is written below: the buffer is only sized (the last camera's sums are not cleared).
        prefix.resize(n + 1, 0.0);
        prefix[0] = 0.0;
        let (mut sum, mut magnitude) = (0.0f64, 0.0f64);
        let sums = &mut prefix[1..];
        if no_false_alarms {
            // The look adds −ln(1 − p_d) to the cell's x; f is submodular, so it adds at most its lone
            // value (exactly that on a cell nothing covers). A lone value not computed is a NaN, and so is
            // −ln(1 − p_d)·slope = ∞·0 at p_d = 1: `least` passes over a NaN in its first argument.
            let least = |x: f64, y: f64| if x < y { x } else { y };
            let lone = &memo.lone[..n];
            for (((&k, &log_miss), &lone), out) in slots.cell.iter().zip(&slots.log_miss).zip(lone).zip(sums) {
                let (room, slope) = self.room_slope[k as usize];
                let most = least(lone, least(-log_miss * slope, room));
                sum += most;
                magnitude += most.abs();
                *out = sum;
            }
        } else {
            let SlotMemo { lone, .. } = &mut *memo;
            for (s, out) in sums.iter_mut().enumerate() {
                let (room, _) = bounds.cells[slots.cell[s] as usize];
                let most = if room.is_nan() {
                    prep.lone(problem, c, s, lone, &mut entropies)
                } else {
                    room
                };
                sum += most;
                magnitude += most.abs();
                *out = sum;
            }
        }
        // Each prefix sum is within n·ε·Σ|v| of its exact value (recursive summation of n terms); a
        // run's difference is within twice that, and adding it to the total rounds once more.
        let rounding_per_run = 4.0 * (n as f64 + 1.0) * f64::EPSILON * magnitude;
        SlotBounds {
            prefix,
            rounding_per_run,
        }
    }

    /// An upper bound on `problem.total(self.gain(c, a))`, with a margin for rounding, that needs no
    /// logarithm per cell: the look's cells through `slot_bounds` ([`Accumulator::slot_bounds`]: without
    /// false alarms the least of a cell's room, the x the look adds times the slope of its term, and its
    /// lone gain when computed; a cell nothing covers has the room h(p) and the slope −p·ln p), a target
    /// nothing sees yet its lone gain (as in `gain`), a seen target the least of its lone gain (its term is
    /// submodular wherever the exact expectation enumerates its looks, and modular for the paper's
    /// objective) and its tangent bound ([`Accumulator::tangent`]), or else, where the expectation folds
    /// the least likely looks in, ½·ln|I + Σ K + K_x| minus its current term (every term of the
    /// expectation, folded or not, is ½·ln|I + J| for some J ⪯ Σ K + K_x).
    fn upper_gain(&self, bounds: &Bounds, slot_bounds: &SlotBounds, c: usize, a: usize) -> f64 {
        let a = self.prep.rep[c][a];
        let look = &self.problem.looks[c][a];
        let (mut targets, mut scale) = (0.0, 0.0);
        for x in self.prep.targets(c, a) {
            let (lone, t, information) = (x.lone, x.target as usize, self.prep.information(x));
            let g = if let Some(m) = bounds.tangents[t].as_ref().filter(|_| x.q > 0.0) {
                lone.min(x.q.min(1.0) * 0.5 * m.dot(information))
            } else if self.sensors[t].is_empty() || self.lone_bounds_gain(t) {
                lone
            } else if self.prep.interval {
                // Jensen over the looks weighted by their visibilities: every term of the expectation is
                // ½·ln|I + J| with E[J] = Σ q·K.
                whitened_information(&(self.mean_information[t] + information * x.q.min(1.0))) - self.target_terms[t]
            } else {
                whitened_information(&(self.all_information[t] + information)) - self.target_terms[t]
            };
            targets += g;
            scale += g.abs() + self.target_terms[t].abs();
        }
        let mut exploration = 0.0;
        let runs = self.prep.runs(c, a);
        let prefix = &slot_bounds.prefix;
        for &(first, end) in runs {
            exploration += prefix[end as usize] - prefix[first as usize];
        }
        let rounding = runs.len() as f64 * slot_bounds.rounding_per_run;
        // The cells' values enter a gain through sums of lone values, of terms with the look and of the
        // set's terms.
        let scale_cells = 2.0 * exploration.abs() + bounds.scale;
        let p = self.problem;
        let upper = p.weight_targets * targets + p.weight_exploration * exploration + look.bonus_nats;
        upper
            + p.weight_exploration * rounding
            + 1e-9 * (1.0 + p.weight_targets * scale + p.weight_exploration * scale_cells + look.bonus_nats.abs())
    }

    /// Target t's gain from one more (whitened) look given its subsets and its current term; with the
    /// look's information number `id`, the sum over the subsets (which does not depend on the look's
    /// visibility) is recalled from the decision's memo when the target has the same looks.
    fn target_gain(&self, t: usize, subsets: &[(f64, Matrix4<f64>)], extra: &Sensor, id: Option<u32>) -> f64 {
        let current = self.target_terms[t];
        if extra.q <= 0.0 {
            return 0.0;
        }
        let compute = || subsets_sum(subsets, extra);
        let with = match id {
            None => compute(),
            Some(id) => self.recall(&self.prep.target_memo, (t, id), t, compute),
        };
        enumerated_gain(with, current, extra)
    }

    /// Target t's gain from one more (whitened) look where its expectation folds the least likely looks
    /// in (it is computed afresh from all its looks); with the look's information number `id`, recalled
    /// from the decision's memo when the target has the same looks and the look the same visibility (at
    /// every pan and tilt of a zoom that holds the target inside the view: the same number, a visibility of 1).
    fn folded_target_gain(&self, t: usize, extra: &Sensor, id: Option<u32>) -> f64 {
        let compute = || target_term(self.problem, &self.sensors[t], Some(extra), self.prep.tolerance_nats).value;
        let with = match id {
            None => compute(),
            Some(id) => self.recall(&self.prep.folded_memo, (t, id, extra.q.to_bits()), t, compute),
        };
        with - self.target_terms[t]
    }

    /// A target t's value recalled from `memo` under `key` when it was computed on the target's present
    /// looks, else computed and kept.
    fn recall<K: std::hash::Hash + Eq>(
        &self,
        memo: &std::cell::RefCell<FastMap<K, (SensorKeys, f64)>>,
        key: K,
        t: usize,
        compute: impl FnOnce() -> f64,
    ) -> f64 {
        let mut memo = memo.borrow_mut();
        match memo.get(&key) {
            Some((keys, value)) if *keys == self.sensor_keys[t] => *value,
            _ => {
                let value = compute();
                memo.insert(key, (self.sensor_keys[t].clone(), value));
                value
            }
        }
    }

    fn add(&mut self, c: usize, a: usize) {
        let a = self.prep.rep[c][a];
        let look = &self.problem.looks[c][a];
        for x in self.prep.targets(c, a) {
            self.add_target(x);
        }
        let (problem, prep) = (self.problem, self.prep);
        let pf = problem.false_alarm_per_cell;
        let slots = prep.slots(c);
        let mut entropies = [EntropyMemo::new(), EntropyMemo::new()];
        let mut term_memo = prep.cell_term_memo.borrow_mut();
        for &(first, end) in prep.runs(c, a) {
            for slot in first as usize..end as usize {
                let k = slots.cell[slot] as usize;
                let next = self.cells[k].after(slots.pd[slot], slots.log_miss[slot], pf);
                self.settle_cell(k, next, &mut term_memo, &mut entropies);
            }
        }
        self.bonus += look.bonus_nats;
    }

    /// One look's target x added to its target's looks ([`Accumulator::add`]).
    #[inline]
    fn add_target(&mut self, x: &LookTarget) {
        let (s, t) = (self.prep.sensor(x), x.target as usize);
        self.sensor_keys[t].push((x.id, s.q.to_bits()));
        let tolerance = self.prep.tolerance_nats;
        if self.defer_terms && !self.sensors[t].is_empty() && !self.unsettled.contains(&x.target) {
            self.unsettled.push(x.target);
        }
        let term = if self.defer_terms && !self.sensors[t].is_empty() {
            Bounded::default()
        } else if self.sensors[t].is_empty() {
            target_term(self.problem, &[], Some(&s), tolerance)
        } else {
            // The sweeps and the assessment add the same looks of a target in the same order.
            let mut memo = self.prep.term_memo.borrow_mut();
            let key = (t, self.sensor_keys[t].clone());
            *memo
                .entry(key)
                .or_insert_with(|| target_term(self.problem, &self.sensors[t], Some(&s), tolerance))
        };
        self.target_terms[t] = term.value;
        self.target_gaps[t] = term.gap;
        self.sensors[t].push(s);
        if s.q > 0.0 {
            self.all_information[t] += s.information;
            self.mean_information[t] += s.information * s.q.min(1.0);
        }
        let live = self.sensors[t].iter().filter(|s| s.q > 0.0).count();
        let subsets = &mut self.subsets[t];
        if live >= self.problem.exact_max_cameras {
            *subsets = None;
        } else if let Some(subsets) = subsets {
            add_to_subsets(subsets, &s);
        }
    }

    /// Cell k put at state `next` (its products; its term is a function of them alone): the term, ln of the
    /// quiet chance and the state's number recalled from the decision's last states of this cell, or
    /// computed and numbered anew; its room and slope.
    #[inline(always)]
    fn settle_cell(
        &mut self,
        k: usize,
        mut next: CellState,
        term_memo: &mut [TermWays],
        entropies: &mut [EntropyMemo; 2],
    ) {
        let (problem, prep) = (self.problem, self.prep);
        let pf = problem.false_alarm_per_cell;
        let key = [next.miss.to_bits(), next.log_miss.to_bits(), next.quiet.to_bits()];
        let ways = &mut term_memo[k];
        let way = match ways.iter().find(|w| w.key == key) {
            Some(w) => *w,
            None => {
                let (term, log_quiet) = if pf == 0.0 {
                    cell_term_and_log_quiet(problem.cells[k], prep.p_log_p[k], next.miss, next.log_miss)
                } else {
                    (prep.term(problem, k, &next, entropies), 0.0)
                };
                let id = prep.next_state.get();
                prep.next_state.set(id + 1);
                let w = CellWay {
                    key,
                    term,
                    log_quiet,
                    id,
                };
                ways.copy_within(0..CELL_WAYS - 1, 1);
                ways[0] = w;
                w
            }
        };
        (next.term, next.log_quiet) = (way.term, way.log_quiet);
        self.cells[k] = next;
        self.cell_ids[k] = way.id;
        self.room_slope[k] = room_and_slope(problem.cells[k], prep.h_exist[k], prep.p_log_p[k], &next, pf);
    }

    /// This accumulator, which holds the looks of `settings` but `skip`'s (or all of them) for every
    /// cell and target the looks `refold` do not see, made that set of looks everywhere: the cells and
    /// targets the looks of `refold` see are set back to no look and the looks of `settings` but `skip`'s
    /// that see them added again in the cameras' order, each cell's state settled once at the end and each
    /// target's term once on all its looks. Every value is then the one `add` would make from no look,
    /// adding the cameras in order (the same operations in the same order: the same bits); only the
    /// states' numbers may differ, which name states for the memos and change no value.
    fn refold(&mut self, settings: &[usize], skip: Option<usize>, refold: &[(usize, usize)], marks: &mut RefoldMarks) {
        let (problem, prep) = (self.problem, self.prep);
        let pf = problem.false_alarm_per_cell;
        let RefoldMarks { cell, cells, target } = marks;
        cell.resize(problem.cells.len(), 0);
        target.resize(problem.targets.len(), false);
        cells.clear();
        let mut targets: smallvec::SmallVec<[u32; 64]> = smallvec::SmallVec::new();
        for &(c, a) in refold {
            let a = prep.rep[c][a];
            let slots = prep.slots(c);
            for &(first, end) in prep.runs(c, a) {
                for &k in &slots.cell[first as usize..end as usize] {
                    if cell[k as usize] == 0 {
                        cell[k as usize] = 1;
                        cells.push(k);
                    }
                }
            }
            for x in prep.targets(c, a) {
                if !target[x.target as usize] {
                    target[x.target as usize] = true;
                    targets.push(x.target);
                }
            }
        }
        // The refolded cells lie from `lowest` to `highest`: a setting whose cells ascend has none before
        // or after them.
        let (mut lowest, mut highest) = (u32::MAX, 0u32);
        for &k in cells.iter() {
            (lowest, highest) = (lowest.min(k), highest.max(k));
            let k = k as usize;
            self.cells[k] = CellState::UNSEEN;
            self.cell_ids[k] = prep.unseen;
            self.room_slope[k] = prep.unseen_room_slope[k];
        }
        let objective = problem.objective;
        for &t in &targets {
            let t = t as usize;
            self.sensors[t].clear();
            self.sensor_keys[t].clear();
            self.all_information[t] = Matrix4::zeros();
            self.mean_information[t] = Matrix4::zeros();
            // The subsets start again from the empty set in the buffer they had.
            match (&mut self.subsets[t], objective == Objective::Exact) {
                (Some(subsets), true) => {
                    subsets.clear();
                    subsets.push((1.0, Matrix4::zeros()));
                }
                (slot, exact) => *slot = exact.then(|| vec![(1.0, Matrix4::zeros())]),
            }
            self.target_terms[t] = 0.0;
            self.target_gaps[t] = 0.0;
        }
        let defer = std::mem::replace(&mut self.defer_terms, true);
        self.bonus = 0.0;
        for (c, &a) in settings.iter().enumerate() {
            if Some(c) == skip {
                continue;
            }
            let a = prep.rep[c][a];
            for x in prep.targets(c, a) {
                if target[x.target as usize] {
                    self.add_target(x);
                }
            }
            let slots = prep.slots(c);
            'runs: for &(first, end) in prep.runs(c, a) {
                let (mut first, end) = (first as usize, end as usize);
                if slots.ascending {
                    if slots.cell[first] > highest {
                        break;
                    }
                    first += slots.cell[first..end].partition_point(|&k| k < lowest);
                }
                for slot in first..end {
                    let k = slots.cell[slot];
                    if slots.ascending && k > highest {
                        break 'runs;
                    }
                    let k = k as usize;
                    if cell[k] != 0 {
                        self.cells[k] = self.cells[k].after(slots.pd[slot], slots.log_miss[slot], pf);
                        cell[k] = 2;
                    }
                }
            }
            self.bonus += problem.looks[c][a].bonus_nats;
        }
        let mut entropies = [EntropyMemo::new(), EntropyMemo::new()];
        let mut term_memo = prep.cell_term_memo.borrow_mut();
        for &k in cells.iter() {
            let k = k as usize;
            if cell[k] == 2 {
                self.settle_cell(k, self.cells[k], &mut term_memo, &mut entropies);
            }
            cell[k] = 0;
        }
        drop(term_memo);
        for &t in &targets {
            target[t as usize] = false;
        }
        self.settle_terms();
        self.defer_terms = defer;
    }

    /// How far the weighted objective may lie above the enumerated one: w_t · Σ of the targets' gaps.
    fn gap(&self) -> f64 {
        self.problem.weight_targets * self.target_gaps.iter().sum::<f64>()
    }

    fn terms(&self) -> Terms {
        Terms {
            targets_nats: self.target_terms.iter().sum(),
            exploration_nats: self.cells.iter().map(|cell| cell.term).sum(),
            bonus_nats: self.bonus,
        }
    }
}

/// A weighted gain Δ((c, a) | S) known to lie in `lo..=hi` ([`Accumulator::gain_interval`]), with what
/// computes it exactly later ([`Accumulator::resolve`]): the exploration and rewards as they were, and
/// per target of the look its part, or where it was bracketed the target, how many looks it had and its
/// term then.
#[derive(Clone)]
struct GainInterval {
    lo: f64,
    hi: f64,
    /// The gain, once known (then `lo` = `hi` = it).
    exact: Option<f64>,
    parts: Vec<DeferredPart>,
    exploration: f64,
    bonus: f64,
    /// How deep its brackets split on the first detections.
    depth: usize,
}

/// The fewest subsets of detecting looks at which a gain interval brackets a target whose expectation
/// enumerates them, rather than summing them (the bracket costs 2n + 1 determinants for n uncertain looks,
/// the sum 2^n).
const ENUMERATED_BRACKETED: usize = 32;

/// How deep [`GainInterval::narrow`] splits brackets before it enumerates, with a tolerance of 0
/// ([`Prepared::deepest`]).
const DEEPEST: usize = 2;

impl Prepared {
    /// How deep an interval's brackets are split before its gain is computed: [`DEEPEST`] where every
    /// subset is enumerated; with a tolerance, none, since a bounded term whose looks almost surely see
    /// costs fewer determinants than the bracket split once (about n²/2 against n²).
    fn deepest(&self) -> usize {
        if self.tolerance_nats > 0.0 {
            0
        } else {
            DEEPEST
        }
    }
}

impl GainInterval {
    /// The interval narrowed by one step of `acc`: its brackets split one level deeper, or past
    /// [`DEEPEST`] its widest bracketed target computed ([`Accumulator::folded_part`]; the first on ties)
    /// and the ends tightened; with no bracketed target left, the gain ([`Accumulator::resolve`], the
    /// parts summed in order: the same bits as [`Accumulator::gain_with`]).
    fn narrow_one(&mut self, acc: &Accumulator<'_>) {
        if self.exact.is_some() {
            return;
        }
        if self.depth < acc.prep.deepest() {
            acc.deepen(self);
            return;
        }
        let mut widest: Option<(usize, f64)> = None;
        for (i, part) in self.parts.iter().enumerate() {
            if let DeferredPart::Folded { bracket: (l, u), .. } = *part {
                if widest.is_none_or(|(_, w)| u - l > w) {
                    widest = Some((i, u - l));
                }
            }
        }
        if let Some((i, _)) = widest {
            if let DeferredPart::Folded {
                target,
                looks,
                look,
                current,
                enumerated,
                at_mean,
                bracket,
            } = self.parts[i]
            {
                if at_mean {
                    // The two-determinant bracket first gives way to the mean field's.
                    let (l, u) = acc.part_bracket(target, looks, &look, current, enumerated, 0);
                    self.parts[i] = DeferredPart::Folded {
                        target,
                        looks,
                        look,
                        current,
                        bracket: (bracket.0.max(l), bracket.1.min(u)),
                        enumerated,
                        at_mean: false,
                    };
                } else {
                    self.parts[i] = DeferredPart::Exact(acc.folded_part(target, looks, &look, current, enumerated));
                }
            }
        }
        if self.parts.iter().any(|p| matches!(p, DeferredPart::Folded { .. })) {
            acc.tighten(self);
            return;
        }
        let g = acc.resolve(self);
        (self.lo, self.hi, self.exact) = (g, g, Some(g));
    }
}

/// One target's part of a [`GainInterval`].
#[derive(Clone, Copy)]
enum DeferredPart {
    Exact(f64),
    Folded {
        target: u32,
        looks: u32,
        look: LookTarget,
        current: f64,
        /// The bracket of the target's term with the look (raised by the tolerance) at the interval's depth.
        bracket: (f64, f64),
        /// Whether the target's expectation enumerates its subsets ([`Accumulator::part_bracket`]).
        enumerated: bool,
        /// Whether the bracket is still the one at the mean ([`Accumulator::mean_bracket`]).
        at_mean: bool,
    },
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
    // The subsets that miss it, then those that detect it (in the same order, copied in one piece), each
    // without weight left out.
    let n = subsets.len();
    subsets.extend_from_within(..);
    let (miss, detect) = subsets.split_at_mut(n);
    miss.iter_mut().for_each(|(w, _)| *w *= 1.0 - s.q);
    for (w, j) in detect {
        *w *= s.q;
        *j += s.information;
    }
    subsets.retain(|(w, _)| *w > 0.0);
}

/// Σ_D w_D·½·ln|I + J_D + K| over a target's subsets D of detecting looks, for one more look of
/// whitened information K ([`Accumulator::target_gain`]).
fn subsets_sum(subsets: &[(f64, Matrix4<f64>)], extra: &Sensor) -> f64 {
    subsets
        .iter()
        .map(|(w, j)| w * whitened_information(&(j + extra.information)))
        .sum()
}

/// An enumerated target's gain from one more look (visibility q > 0) given `with`
/// ([`subsets_sum`]) and its term `current`: E[I(S ∪ x)] − E[I(S)] = q·(with − current).
fn enumerated_gain(with: f64, current: f64, extra: &Sensor) -> f64 {
    if extra.q >= 1.0 {
        with - current
    } else {
        extra.q * (with - current)
    }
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
    /// How far `total_nats` may lie above the exact objective of the chosen settings, nats: 0 where every
    /// target's expectation was enumerated; where subsets were bounded (a tolerance, and a target with
    /// more live looks than the exact expectation enumerates), the bounded terms are upper bounds, so the
    /// chosen settings are worth at least `total_nats − loss_bound_nats` and nothing more than
    /// `bound_nats` under the exact objective: the approximation costs at most this against it.
    pub loss_bound_nats: f64,
    /// Objective evaluations (full or marginal) the search made. Greedy: every gain it weighs counts — one
    /// recalled because nothing it depends on changed (a current lazy entry, a repeated sweep, the runner-ups
    /// of the last sweep) or ruled out by its upper bound too — so the count measures the search, not its
    /// caches and bounds. Exact: the gains computed (branch and bound computes fewer than exhaustive search,
    /// which computes one per joint setting), plus the assessment of the choice.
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
    #[error("camera {camera}'s setting {setting} sees {cells} cells, its slot layout's setting another number")]
    LayoutMismatch {
        camera: usize,
        setting: usize,
        cells: usize,
    },
}

fn check(problem: &Problem) -> Result<(), SearchError> {
    if let Some(camera) = problem.looks.iter().position(|l| l.is_empty()) {
        return Err(SearchError::NoSettings { camera });
    }
    if let Some(u) = &problem.layout {
        for (camera, settings) in problem.looks.iter().enumerate() {
            for (setting, look) in settings.iter().enumerate() {
                let runs = u
                    .cameras
                    .get(camera)
                    .and_then(|&lc| u.layout.cameras.get(lc))
                    .zip(u.settings.get(camera).and_then(|s| s.get(setting)))
                    .and_then(|(slots, &la)| slots.runs.range.get(la).map(|_| slots.runs.of(la)));
                let seen = runs.map(|r| r.iter().map(|&(first, end)| (end - first) as usize).sum::<usize>());
                if seen != Some(look.cells.len()) {
                    let cells = look.cells.len();
                    return Err(SearchError::LayoutMismatch { camera, setting, cells });
                }
            }
        }
    }
    Ok(())
}

/// The terms, the cameras' parts and the bound of a fixed joint setting.
pub fn assess(problem: &Problem, settings: &[usize]) -> Result<Decision, SearchError> {
    assess_in(problem, settings, &mut Scratch::default())
}

/// [`assess`] with the buffers of `scratch` (a former decision's, or fresh), left there for the next.
pub fn assess_in(problem: &Problem, settings: &[usize], scratch: &mut Scratch) -> Result<Decision, SearchError> {
    check(problem)?;
    let prep = Prepared::new(problem, scratch, Mode::EXACT)?;
    let d = assess_prepared(problem, &prep, settings, &mut []);
    prep.recycle(scratch);
    Ok(d)
}

/// One camera's sweep of its settings given the other cameras' (coordinate ascent): the joint setting
/// it started from, the others' looks and terms, and each setting's weighted gain given the others,
/// computed when first asked (per representative look) and bounded from above before that.
#[derive(Clone)]
struct Sweep<'a> {
    camera: usize,
    settings: Vec<usize>,
    others_acc: Accumulator<'a>,
    others: Terms,
    /// Per setting (read at its representative's: [`Sweep::upper`]), an upper bound on its gain
    /// (`f64::INFINITY` when gains are not bounded), tightened where [`Sweep::gain_unless_below`] found a
    /// better one.
    upper: Vec<f64>,
    /// Per representative setting, its gain when computed.
    gains: Vec<Option<f64>>,
    /// Per representative setting, an interval that holds its gain when one was taken
    /// ([`Accumulator::gain_interval`]; only where the searches decide by intervals).
    intervals: Vec<Option<GainInterval>>,
}

impl<'a> Sweep<'a> {
    /// Camera `c`'s sweep given the others of `settings`.
    fn new(problem: &'a Problem, prep: &'a Prepared, settings: &[usize], c: usize) -> Sweep<'a> {
        let mut before = Accumulator::new(problem, prep);
        before.defer_terms = prep.interval;
        for (c2, &a2) in settings.iter().enumerate().take(c) {
            before.add(c2, a2);
        }
        Sweep::after(before, settings, c)
    }

    /// Camera `c`'s sweep given the others of `settings`, from `before`, the looks of the cameras before
    /// it (the others are added in the cameras' order either way: the same bits).
    fn after(before: Accumulator<'a>, settings: &[usize], c: usize) -> Sweep<'a> {
        let prep = before.prep;
        let mut others_acc = before;
        others_acc.defer_terms = prep.interval;
        for (c2, &a2) in settings.iter().enumerate().skip(c + 1) {
            others_acc.add(c2, a2);
        }
        others_acc.settle_terms();
        others_acc.defer_terms = false;
        Sweep::of_others(others_acc, settings, c)
    }

    /// Camera `c`'s sweep given `others_acc`, the looks of `settings` but camera c's.
    fn of_others(others_acc: Accumulator<'a>, settings: &[usize], c: usize) -> Sweep<'a> {
        let (problem, prep) = (others_acc.problem, others_acc.prep);
        let n = problem.looks[c].len();
        let upper = if prep.bounded {
            let bounds = others_acc.bounds();
            let slot_bounds = others_acc.slot_bounds(&bounds, c);
            let rep = &prep.rep[c];
            let mut upper: Vec<f64> = Vec::with_capacity(n);
            for a in 0..n {
                // A setting's bound is its look's (the same computation), taken once but by the reference.
                let u = if rep[a] < a && !prep.reference {
                    upper[rep[a]]
                } else {
                    others_acc.upper_gain(&bounds, &slot_bounds, c, a)
                };
                upper.push(u);
            }
            upper
        } else {
            vec![f64::INFINITY; n]
        };
        Sweep {
            camera: c,
            settings: settings.to_vec(),
            others: others_acc.terms(),
            others_acc,
            upper,
            gains: vec![None; n],
            intervals: vec![None; n],
        }
    }

    /// An interval that holds setting `a`'s weighted gain given the others: the gain where it is known
    /// or nothing is bracketed ([`Accumulator::gain_interval`]).
    fn interval(&mut self, a: usize) -> (f64, f64) {
        let r = self.others_acc.prep.rep[self.camera][a];
        if let Some(g) = self.gains[r] {
            return (g, g);
        }
        if let Some(i) = &self.intervals[r] {
            return (i.lo, i.hi);
        }
        let g = self.others_acc.gain_interval(self.camera, r);
        if let Some(exact) = g.exact {
            self.gains[r] = Some(exact);
        }
        let ends = (g.lo, g.hi);
        self.intervals[r] = Some(g);
        ends
    }

    /// Setting `a`'s interval narrowed by one step ([`GainInterval::narrow_one`]: split deeper, or one
    /// bracketed target computed), its gain kept once every target is (the same bits as [`Sweep::gain`]);
    /// without an interval, its gain computed.
    fn narrow(&mut self, a: usize) {
        let r = self.others_acc.prep.rep[self.camera][a];
        match &mut self.intervals[r] {
            Some(i) if i.exact.is_none() => {
                i.narrow_one(&self.others_acc);
                if let Some(g) = i.exact {
                    self.gains[r] = Some(g);
                }
            }
            _ => {
                self.gain(r);
            }
        }
    }

    /// Whether setting `a`'s gain is known, not only held in an interval.
    fn known(&self, a: usize) -> bool {
        self.gains[self.others_acc.prep.rep[self.camera][a]].is_some()
    }

    /// Setting `a`'s weighted gain given the others (the same for settings with the same look).
    fn gain(&mut self, a: usize) -> f64 {
        let r = self.others_acc.prep.rep[self.camera][a];
        if let Some(g) = self.gains[r] {
            return g;
        }
        let g = self
            .others_acc
            .problem
            .total(self.others_acc.gain_with(self.camera, r, true));
        self.gains[r] = Some(g);
        g
    }

    /// Setting `a`'s weighted gain given the others, unless a bound shows it is below `beat`: then `Err`
    /// with that bound ([`Accumulator::gain_unless_below`]), kept as the setting's bound. Where gains are
    /// not bounded, the gain.
    fn gain_unless_below(&mut self, a: usize, beat: f64) -> Result<f64, f64> {
        let r = self.others_acc.prep.rep[self.camera][a];
        if let Some(g) = self.gains[r] {
            return Ok(g);
        }
        if !self.others_acc.prep.bounded {
            return Ok(self.gain(r));
        }
        if self.upper[r] < beat {
            return Err(self.upper[r]);
        }
        let g = self.others_acc.gain_unless_below(self.camera, r, beat);
        match g {
            Ok(g) => self.gains[r] = Some(g),
            Err(bound) => self.upper[r] = self.upper[r].min(bound),
        }
        g
    }

    /// An upper bound on setting `a`'s gain given the others.
    fn upper(&self, a: usize) -> f64 {
        self.upper[self.others_acc.prep.rep[self.camera][a]]
    }

    /// The setting other than `chosen` of largest objective given the others (the first on ties) and that
    /// objective; settings whose bound is below the best so far are not computed.
    fn runner_up(&mut self, chosen: usize) -> Option<(usize, f64)> {
        let base = self.others_acc.problem.total(self.others);
        let mut order: Vec<usize> = (0..self.upper.len()).filter(|&a| a != chosen).collect();
        order.sort_by(|&x, &y| self.upper(y).total_cmp(&self.upper(x)).then(x.cmp(&y)));
        let mut best: Option<(usize, f64)> = None;
        for a in order {
            let Some((b, v)) = best else {
                best = Some((a, base + self.gain(a)));
                continue;
            };
            if base + self.upper(a) < v {
                break;
            }
            // A gain below this is, added to the base, below the best beyond rounding.
            let beat = v - base - 1e-9 * (1.0 + v.abs() + base.abs());
            let gain = if self.others_acc.prep.interval {
                // Narrowed one target at a time until it is below `beat` or known.
                loop {
                    if self.interval(a).1 < beat {
                        break Err(());
                    }
                    if self.known(a) {
                        break Ok(self.gain(a));
                    }
                    self.narrow(a);
                }
            } else {
                self.gain_unless_below(a, beat).map_err(|_| ())
            };
            if let Ok(g) = gain {
                let value = base + g;
                if value > v || (value == v && a < b) {
                    best = Some((a, value));
                }
            }
        }
        best
    }
}

/// One camera's step of coordinate ascent where the searches decide by intervals: the setting the exact
/// step takes (from `current`, each other setting in order taken when its gain exceeds the best so far by
/// more than rounding, 10⁻¹² relative), with gains held as intervals ([`Sweep::interval`]) and computed
/// only where an interval does not decide a comparison. The threshold t(b) = b + 10⁻¹²·max(|b|, 1) rises
/// with b for b ≥ 0, so g ≤ t(best) holds when g's upper end is at most t(best's lower end), and
/// g > t(best) when g's lower end exceeds t(best's upper end); a best below 0 is made exact.
fn ascend_by_intervals(sweep: &mut Sweep<'_>, current: usize) -> usize {
    let threshold = |b: f64| b + 1e-12 * b.abs().max(1.0);
    let mut best = current;
    let rep = &sweep.others_acc.prep.rep[sweep.camera];
    for a in 0..sweep.upper.len() {
        // A setting of the best's look has its gain, bit for bit: no strict improvement.
        if a == current || rep[a] == rep[best] {
            continue;
        }
        loop {
            let (lo, hi) = sweep.interval(best);
            if lo < 0.0 && !sweep.known(best) {
                sweep.gain(best);
                continue;
            }
            // A setting whose bound is not an improvement is not computed (its gain is at most its bound).
            if sweep.upper(a) <= threshold(lo) {
                break;
            }
            let (a_lo, a_hi) = sweep.interval(a);
            if a_hi <= threshold(lo) {
                break;
            }
            if a_lo > threshold(hi) {
                best = a;
                break;
            }
            // Open: the wider of the two narrowed.
            if !sweep.known(best) && (hi - lo >= a_hi - a_lo || sweep.known(a)) {
                sweep.narrow(best);
            } else {
                sweep.narrow(a);
            }
        }
    }
    best
}

/// max(0, max_a Δ((c, a) | S)) for the set of looks `full`, weighted: settings in order of their upper
/// bounds, stopping at the first bound that cannot beat the best (the same maximum as over all of them).
/// Where f is submodular a setting's gain given the other cameras, when camera c's sweep computed it,
/// bounds its gain on S too (S without c is a subset of S), with a margin for rounding.
fn best_extra_gain(full: &Accumulator<'_>, bounds: Option<&Bounds>, c: usize, sweep: &Sweep<'_>) -> f64 {
    let problem = full.problem;
    let rep = &full.prep.rep[c];
    let reps: Vec<usize> = (0..rep.len()).filter(|&a| rep[a] == a).collect();
    let mut best = 0.0f64;
    match bounds {
        Some(bounds) => {
            let slot_bounds = full.slot_bounds(bounds, c);
            // A bound on a gain given the others bounds it on S too.
            let given_others = |a: usize| match sweep.gains[a] {
                Some(g) if full.prep.submodular => g + 1e-9 * (1.0 + g.abs()),
                _ if full.prep.submodular => sweep.upper[a],
                _ => f64::INFINITY,
            };
            let mut order: Vec<(f64, usize)> = reps
                .iter()
                .map(|&a| (full.upper_gain(bounds, &slot_bounds, c, a).min(given_others(a)), a))
                .collect();
            order.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
            for (upper, a) in order {
                if upper <= best {
                    break;
                }
                // A gain held at most `best` leaves the maximum as it is: its interval is narrowed one
                // target at a time until it is, or the gain is known.
                if full.prep.interval {
                    let mut g = full.gain_interval(c, a);
                    while g.exact.is_none() && g.hi > best {
                        g.narrow_one(full);
                    }
                    if let Some(g) = g.exact.filter(|_| g.hi > best) {
                        best = best.max(g);
                    }
                    continue;
                }
                if let Ok(g) = full.gain_unless_below(c, a, best) {
                    best = best.max(g);
                }
            }
        }
        None => {
            for a in reps {
                best = best.max(problem.total(full.gain_with(c, a, true)));
            }
        }
    }
    best
}

/// `sweeps[c]`, when given, is camera c's sweep; it is used when it started from `settings` (the same
/// computation, so the same bits).
fn assess_prepared<'a>(
    problem: &'a Problem,
    prep: &'a Prepared,
    settings: &[usize],
    sweeps: &mut [Option<Sweep<'a>>],
) -> Decision {
    let mut full = Accumulator::new(problem, prep);
    for (c, &a) in settings.iter().enumerate() {
        full.add(c, a);
    }
    let terms = full.terms();
    let total_nats = problem.total(terms);
    let loss_bound_nats = full.gap();
    let bounds = prep.bounded.then(|| full.bounds());
    let mut evaluations = 0u64;
    let mut cameras = Vec::with_capacity(settings.len());
    let mut bound_nats = total_nats;
    for (c, &a) in settings.iter().enumerate() {
        let mut fresh = None;
        let sweep = match sweeps.get_mut(c) {
            Some(Some(s)) if s.settings == settings => s,
            _ => fresh.insert(Sweep::new(problem, prep, settings, c)),
        };
        let marginal = terms.minus(sweep.others);
        // The runner-up first: the gains it computes bound the extra gains.
        let runner_up = sweep.runner_up(a);
        let best_extra = best_extra_gain(&full, bounds.as_ref(), c, sweep);
        // Every setting is weighed twice (its extra gain on S, its objective given the others), computed
        // or ruled out by its bound.
        evaluations += 2 * problem.looks[c].len() as u64;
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
        loss_bound_nats,
        evaluations,
    }
}

/// The exact optimum over every joint setting; ties go to the first in lexicographic order of the
/// settings' indices (camera 0 most significant). Where f is provably monotone submodular (see
/// `Prepared::submodular`) this is a branch and bound over the cameras in order ([`exact_exhaustive`]
/// otherwise, the same choice); `Decision::evaluations` counts the gains it computed.
///
/// A node fixes the settings of the first cameras (S); no completion is worth more than
/// f(S) + Σ_{c remaining} max_a Δ((c, a) | S), and Δ((c, a) | S) bounds the gain of (c, a) in every node
/// below. Children are visited best bound first; a node or a leaf is left out only when its bound, plus
/// an allowance for rounding, is below the best objective found, so the optimum and its tie-breaking
/// are those of exhaustive search.
pub fn exact(problem: &Problem, limit: u64) -> Result<Decision, SearchError> {
    exact_in(problem, limit, &mut Scratch::default())
}

/// [`exact`] with the buffers of `scratch` (a former decision's, or fresh), left there for the next.
///
/// Cameras of different components ([`components`]) are searched apart, each component exactly: the
/// limit applies to each component's joint settings.
pub fn exact_in(problem: &Problem, limit: u64, scratch: &mut Scratch) -> Result<Decision, SearchError> {
    decomposed(problem, scratch, |p, s| exact_search(p, limit, true, s))
}

/// Exhaustive search over every joint setting, depth first: each camera's setting is added to the
/// looks of the cameras before it, and the last camera's settings are scored by their gains on those;
/// ties go to the first in lexicographic order of the settings' indices (camera 0 most significant).
/// [`exact`]'s reference.
pub fn exact_exhaustive(problem: &Problem, limit: u64) -> Result<Decision, SearchError> {
    decomposed(problem, &mut Scratch::default(), |p, s| {
        exact_search(p, limit, false, s)
    })
}

fn exact_search(problem: &Problem, limit: u64, prune: bool, scratch: &mut Scratch) -> Result<Decision, SearchError> {
    check(problem)?;
    let joint = problem.joint_settings();
    if joint > limit {
        return Err(SearchError::TooLarge { joint, limit });
    }
    let prep = Prepared::new(problem, scratch, Mode::EXACT)?;
    let mut best: Best = None;
    let mut current = vec![0usize; problem.looks.len()];
    let mut evaluations = 0u64;
    let root = Accumulator::new(problem, &prep);
    if prune && prep.submodular {
        let upper: Vec<Vec<f64>> = (0..problem.looks.len())
            .map(|c| gains_given(&root, c, &mut evaluations))
            .collect();
        let scale = upper
            .iter()
            .map(|u| u.iter().fold(0.0f64, |m, g| m.max(g.abs())))
            .sum::<f64>();
        let mut search = Branch {
            current,
            best,
            evaluations,
            scale,
            spare: Vec::new(),
        };
        search.descend(&root, 0, &upper);
        (best, evaluations) = (search.best, search.evaluations);
    } else {
        descend(problem, &root, 0, &mut current, &mut best, &mut evaluations);
    }
    let (_, settings) = best.expect("at least one joint setting was evaluated");
    let mut d = assess_prepared(problem, &prep, &settings, &mut []);
    d.evaluations += evaluations;
    drop(root);
    prep.recycle(scratch);
    Ok(d)
}

/// The best joint setting found: its objective and settings.
type Best = Option<(f64, Vec<usize>)>;

/// Camera c's weighted gains on `acc`, one per setting (computed once per representative look).
fn gains_given(acc: &Accumulator<'_>, c: usize, evaluations: &mut u64) -> Vec<f64> {
    let rep = &acc.prep.rep[c];
    let mut gains: Vec<f64> = Vec::with_capacity(rep.len());
    for (a, &r) in rep.iter().enumerate() {
        let g = if r == a {
            *evaluations += 1;
            acc.problem.total(acc.gain_with(c, a, true))
        } else {
            gains[r]
        };
        gains.push(g);
    }
    gains
}

/// The branch and bound's state: the settings of the node being visited, the best found, the count.
struct Branch<'a> {
    current: Vec<usize>,
    best: Best,
    evaluations: u64,
    /// The magnitude of the objective's parts, for the rounding allowance.
    scale: f64,
    /// Nodes done with, whose buffers the next children are copied into.
    spare: Vec<Accumulator<'a>>,
}

impl<'a> Branch<'a> {
    /// Whether something bounded by `bound` may still be chosen: it is not below the best by more than
    /// rounding.
    fn may_win(&self, bound: f64) -> bool {
        self.best
            .as_ref()
            .is_none_or(|(v, _)| bound + 1e-9 * (1.0 + bound.abs() + self.scale) >= *v)
    }

    fn offer(&mut self, value: f64) {
        let better = match &self.best {
            None => true,
            Some((v, s)) => value > *v || (value == *v && self.current < *s),
        };
        if better {
            self.best = Some((value, self.current.clone()));
        }
    }

    /// The node `acc` (cameras before `camera` fixed); `upper[i]` bounds the gains of camera
    /// `camera + i`'s settings on `acc`.
    fn descend(&mut self, acc: &Accumulator<'a>, camera: usize, upper: &[Vec<f64>]) {
        let problem = acc.problem;
        let n = problem.looks.len();
        let by_bound = |x: &(f64, usize), y: &(f64, usize)| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1));
        if camera + 1 == n {
            // The leaves, as exhaustive search scores them.
            let base = problem.total(acc.terms());
            let mut order: Vec<(f64, usize)> = upper[0].iter().enumerate().map(|(a, &u)| (base + u, a)).collect();
            order.sort_by(by_bound);
            for (bound, a) in order {
                if !self.may_win(bound) {
                    break;
                }
                self.current[camera] = a;
                self.evaluations += 1;
                let value = base + problem.total(acc.gain_with(camera, a, true));
                self.offer(value);
            }
            return;
        }
        let mut children = Vec::with_capacity(problem.looks[camera].len());
        for a in 0..problem.looks[camera].len() {
            let mut next = match self.spare.pop() {
                Some(mut spare) => {
                    spare.clone_from(acc);
                    spare
                }
                None => acc.clone(),
            };
            next.add(camera, a);
            // A child with two or more cameras left tightens its bounds with its own gains; the last
            // camera's gains on the child are its leaves.
            let upper_next: Vec<Vec<f64>> = if camera + 2 < n {
                upper[1..]
                    .iter()
                    .enumerate()
                    .map(|(i, u)| {
                        let gains = gains_given(&next, camera + 1 + i, &mut self.evaluations);
                        u.iter().zip(gains).map(|(&u, g)| u.min(g)).collect()
                    })
                    .collect()
            } else {
                upper[1..].to_vec()
            };
            let bound = problem.total(next.terms())
                + upper_next
                    .iter()
                    .map(|u| u.iter().fold(0.0f64, |m, &g| m.max(g)))
                    .sum::<f64>();
            children.push(((bound, a), next, upper_next));
        }
        children.sort_by(|x, y| by_bound(&x.0, &y.0));
        let mut children = children.into_iter();
        for ((bound, a), next, upper_next) in children.by_ref() {
            if !self.may_win(bound) {
                self.spare.push(next);
                break;
            }
            self.current[camera] = a;
            self.descend(&next, camera + 1, &upper_next);
            self.spare.push(next);
        }
        self.spare.extend(children.map(|(_, next, _)| next));
    }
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

/// A candidate in the lazy greedy's queue: an upper bound on its gain (its gain when last computed, or
/// [`NOT_COMPUTED`] a bound on it), then the lower camera and setting first on ties; `round` is the
/// number of looks chosen when it was computed (the order ignores it).
#[derive(Clone, Copy)]
struct Candidate {
    gain: f64,
    camera: usize,
    setting: usize,
    round: usize,
    /// In [`lazy_greedy_by_intervals`], the interval of the gain the key bounds ([`NO_INTERVAL`]: the
    /// key is the gain).
    interval: u32,
}

/// A [`Candidate`] whose key is its gain, not an interval's upper end.
const NO_INTERVAL: u32 = u32::MAX;

/// The round of a candidate whose key is a bound on its gain (on the empty set, or on a set of looks
/// chosen so far), not its gain.
const NOT_COMPUTED: usize = usize::MAX;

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
///
/// Settings whose upper bound ([`Accumulator::upper_gain`]) shows they cannot be chosen in a sweep,
/// raise the logged bound or be the runner-up are not computed: the decision is that of
/// [`greedy_unbounded`], bit for bit.
pub fn greedy(problem: &Problem, max_passes: usize) -> Result<Decision, SearchError> {
    greedy_in(problem, max_passes, &mut Scratch::default())
}

/// [`greedy`] with the buffers of `scratch` (a former decision's, or fresh), left there for the next:
/// the replay keeps one for the run. Every target's expectation is enumerated as the objective defines
/// it; cameras of different components ([`components`]) are searched apart.
pub fn greedy_in(problem: &Problem, max_passes: usize, scratch: &mut Scratch) -> Result<Decision, SearchError> {
    greedy_bounded_in(problem, max_passes, 0.0, scratch)
}

/// [`greedy_in`] where a target seen by more looks than the exact expectation enumerates may have its
/// unlikely detection subsets bounded below `tolerance_nats` ([`expected_target_information_bounded`]):
/// the decision's `loss_bound_nats` says what that may cost against the enumerated objective (0 when
/// nothing was bounded, as always with a tolerance of 0).
pub fn greedy_bounded_in(
    problem: &Problem,
    max_passes: usize,
    tolerance_nats: f64,
    scratch: &mut Scratch,
) -> Result<Decision, SearchError> {
    let mode = Mode {
        reference: false,
        tolerance_nats,
    };
    decomposed(problem, scratch, |p, s| greedy_search(p, max_passes, true, s, mode))
}

/// [`greedy`] computing every gain it weighs: its reference.
pub fn greedy_unbounded(problem: &Problem, max_passes: usize) -> Result<Decision, SearchError> {
    decomposed(problem, &mut Scratch::default(), |p, s| {
        greedy_search(p, max_passes, false, s, Mode::EXACT)
    })
}

/// The greedy search as it was before components and bounded subsets (`--search greedy-reference`): the
/// whole problem at once, every subset enumerated, the objective's submodularity judged from the number of
/// cameras. The benchmarks' and the tests' reference for [`greedy_in`].
pub fn greedy_reference_in(
    problem: &Problem,
    max_passes: usize,
    scratch: &mut Scratch,
) -> Result<Decision, SearchError> {
    check(problem)?;
    greedy_search(problem, max_passes, true, scratch, Mode::REFERENCE)
}

/// How a search prepares its problem: as the reference did, or with the cameras that see each target
/// counted and a tolerance for bounding detection subsets.
#[derive(Clone, Copy, Debug)]
struct Mode {
    reference: bool,
    tolerance_nats: f64,
}

impl Mode {
    const REFERENCE: Mode = Mode {
        reference: true,
        tolerance_nats: 0.0,
    };
    const EXACT: Mode = Mode {
        reference: false,
        tolerance_nats: 0.0,
    };
}

/// The components of the camera–target–cell graph: cameras joined when some setting of each may see the
/// same target or the same cell (whatever the visibility or detection chance). Cameras of different
/// components do not interact: a look's gain depends only on the looks of its own component, so every
/// search decides each component as it would inside the whole. Each component lists its cameras in
/// order; components are in the order of their first camera.
pub fn components(problem: &Problem) -> Vec<Vec<usize>> {
    let n = problem.looks.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let join = |parent: &mut Vec<usize>, a: usize, b: usize| {
        let (ra, rb) = (root(parent, a), root(parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    };
    let mut target_camera = vec![usize::MAX; problem.targets.len()];
    for (c, settings) in problem.looks.iter().enumerate() {
        for l in settings.iter().flat_map(|look| &look.targets) {
            match target_camera.get(l.target) {
                Some(&usize::MAX) => target_camera[l.target] = c,
                Some(&other) if other != c => join(&mut parent, other, c),
                _ => {}
            }
        }
    }
    // The targets are few beside the cells: where they join every camera already, the cells need no pass.
    let one = (0..n).all(|c| root(&mut parent, c) == 0);
    let mut cell_camera = vec![usize::MAX; if one { 0 } else { problem.cells.len() }];
    for (c, settings) in problem.looks.iter().enumerate().filter(|_| !one) {
        for look in settings {
            for &(k, _) in &look.cells {
                match cell_camera.get(k) {
                    Some(&usize::MAX) => cell_camera[k] = c,
                    Some(&other) if other != c => {
                        // One join per camera pair that shares a cell is enough: later cells of that pair
                        // find the same roots.
                        cell_camera[k] = c;
                        join(&mut parent, other, c)
                    }
                    _ => {}
                }
            }
        }
    }
    let mut parts: Vec<Vec<usize>> = Vec::new();
    let mut index_of_root = vec![usize::MAX; n];
    for c in 0..n {
        let r = root(&mut parent, c);
        if index_of_root[r] == usize::MAX {
            index_of_root[r] = parts.len();
            parts.push(Vec::new());
        }
        parts[index_of_root[r]].push(c);
    }
    parts
}

/// `solve` on each component of `problem` ([`components`]) alone, the decisions put together: each
/// camera's part from its component's decision (a runner-up's joint objective with the other components'
/// objective added), the terms, objectives, bounds, losses and evaluations summed in the order of the
/// components. With one component, `solve` on the problem itself (the same bits). Summed per component,
/// a value may differ from the whole problem's in its last bits (floating-point addition in another
/// order); the choices are the same.
fn decomposed(
    problem: &Problem,
    scratch: &mut Scratch,
    mut solve: impl FnMut(&Problem, &mut Scratch) -> Result<Decision, SearchError>,
) -> Result<Decision, SearchError> {
    check(problem)?;
    let parts = components(problem);
    if parts.len() <= 1 {
        return solve(problem, scratch);
    }
    let mut decisions = Vec::with_capacity(parts.len());
    for part in &parts {
        let sub = Problem {
            targets: problem.targets.clone(),
            cells: problem.cells.clone(),
            looks: part.iter().map(|&c| problem.looks[c].clone()).collect(),
            objective: problem.objective,
            weight_targets: problem.weight_targets,
            weight_exploration: problem.weight_exploration,
            exact_max_cameras: problem.exact_max_cameras,
            false_alarm_per_cell: problem.false_alarm_per_cell,
            layout: problem.layout.as_ref().map(|u| LayoutUse {
                layout: u.layout.clone(),
                cameras: part.iter().map(|&c| u.cameras[c]).collect(),
                settings: part.iter().map(|&c| u.settings[c].clone()).collect(),
            }),
        };
        decisions.push(solve(&sub, scratch)?);
    }
    let mut whole = Decision {
        cameras: Vec::new(),
        terms: Terms::default(),
        total_nats: 0.0,
        bound_nats: 0.0,
        loss_bound_nats: 0.0,
        evaluations: 0,
    };
    for d in &decisions {
        whole.terms.targets_nats += d.terms.targets_nats;
        whole.terms.exploration_nats += d.terms.exploration_nats;
        whole.terms.bonus_nats += d.terms.bonus_nats;
        whole.total_nats += d.total_nats;
        whole.bound_nats += d.bound_nats;
        whole.loss_bound_nats += d.loss_bound_nats;
        whole.evaluations += d.evaluations;
    }
    let mut cameras: Vec<Option<CameraPart>> = vec![None; problem.looks.len()];
    for (part, d) in parts.iter().zip(&decisions) {
        let others = whole.total_nats - d.total_nats;
        for (&c, p) in part.iter().zip(&d.cameras) {
            let mut p = *p;
            p.runner_up = p.runner_up.map(|(a, v)| (a, v + others));
            cameras[c] = Some(p);
        }
    }
    whole.cameras = cameras
        .into_iter()
        .map(|p| p.expect("every camera is in a component"))
        .collect();
    Ok(whole)
}

/// Where a candidate stands against the lazy queue ([`lazy_greedy_by_intervals`]): its key surely the
/// highest, surely not, or open against the key of the interval named.
enum Verdict {
    Above,
    Below,
    Open(u32),
}

/// The lazy greedy of [`greedy_search`] where the searches decide by intervals (`Prepared::interval`):
/// the same pops, recomputations, choices and evaluation count as the lazy greedy over exact gains, with
/// a recomputed gain held as an interval ([`Accumulator::gain_interval`]) and made exact only where
/// the order of two keys depends on it.
///
/// The exact lazy greedy's run is fixed by the order of its keys: it pops the highest key (ties to the
/// lower camera and setting), recomputes it when stale, and takes it when it is not below the next key.
/// Here a key is an interval holding the exact one: the candidate popped (highest upper end) is the
/// exact run's top when its lower end ranks above the next candidate's upper end, which ranks above
/// every other key; a recomputed gain is taken when its lower end ranks above the next key's upper end,
/// and put back when its upper end ranks below the next's lower end. Otherwise one of the two intervals
/// is narrowed ([`GainInterval::narrow_one`]: split deeper, then one bracketed target at a time computed
/// on the looks it was taken on, and once all are, the same bits as the exact run's key) and the
/// comparison is made again. Two candidates that share an interval (the same look) tie and rank by
/// camera and setting whatever its width, but while it is open a third key may lie between its ends: so
/// a candidate is compared with the first key of another interval, its own interval's keys passed over
/// (without the third key, per-target narrowing, which leaves many shared intervals open, once took a
/// look below it; before, the shared interval was narrowed until exact). So every comparison decides as the exact run's
/// does — exactly, with no tolerance — and stale keys stay the exact run's (they need not bound the
/// current gains where f is not submodular; the run is the same either way).
fn lazy_greedy_by_intervals(
    acc: &mut Accumulator<'_>,
    heap: &mut BinaryHeap<Candidate>,
    settings: &mut [Option<usize>],
    evaluations: &mut u64,
) {
    let (problem, prep) = (acc.problem, acc.prep);
    let n = settings.len();
    let mut intervals: Vec<GainInterval> = Vec::new();
    // This round's intervals per camera per representative look.
    let mut this_round: Vec<Vec<Option<u32>>> = problem.looks.iter().map(|l| vec![None; l.len()]).collect();
    // (lower end, upper end, exact) of a candidate's key.
    let ends = |intervals: &[GainInterval], x: &Candidate| match x.interval {
        NO_INTERVAL => (x.gain, x.gain, true),
        i => {
            let g = &intervals[i as usize];
            (g.lo, g.hi, g.exact.is_some())
        }
    };
    // Whether x's key surely ranks above y's, and so above every key y's ranks above (x and y of two
    // intervals: `versus` passes over the keys of x's own).
    let above = |intervals: &[GainInterval], x: &Candidate, y: &Candidate| {
        Candidate {
            gain: ends(intervals, x).0,
            ..*x
        } > Candidate {
            gain: ends(intervals, y).1,
            ..*y
        }
    };
    // The queue's head made a live candidate whose key is its interval's upper end as it is now.
    let tidy = |heap: &mut BinaryHeap<Candidate>, intervals: &[GainInterval], settings: &[Option<usize>]| {
        while let Some(&head) = heap.peek() {
            if settings[head.camera].is_some() {
                heap.pop();
                continue;
            }
            let hi = ends(intervals, &head).1;
            if hi < head.gain {
                heap.pop();
                heap.push(Candidate { gain: hi, ..head });
                continue;
            }
            break;
        }
    };
    // Where x stands against the queue (x not in it): the keys of x's own interval tie with it and rank
    // by camera and setting whatever the interval's width, so they are passed over, and x ranks below
    // one of them that ranks above it; against the first key of another interval (the queue tidied),
    // above, below or open.
    let versus =
        |heap: &mut BinaryHeap<Candidate>, intervals: &[GainInterval], settings: &[Option<usize>], x: &Candidate| {
            let mut passed: smallvec::SmallVec<[Candidate; 8]> = smallvec::SmallVec::new();
            let verdict = loop {
                tidy(heap, intervals, settings);
                let Some(&next) = heap.peek() else { break Verdict::Above };
                if x.interval != NO_INTERVAL && next.interval == x.interval {
                    if (Candidate { gain: 0.0, ..next }) > (Candidate { gain: 0.0, ..*x }) {
                        break Verdict::Below;
                    }
                    passed.push(heap.pop().expect("peeked"));
                    continue;
                }
                break if above(intervals, x, &next) {
                    Verdict::Above
                } else if above(intervals, &next, x) {
                    Verdict::Below
                } else {
                    Verdict::Open(next.interval)
                };
            };
            heap.extend(passed);
            verdict
        };
    // Narrows the wider of x's interval and the other's where both are open, else the open one.
    let narrow = |intervals: &mut [GainInterval], x: &Candidate, other: u32, acc: &Accumulator<'_>| {
        let open = |i: u32| (i != NO_INTERVAL && intervals[i as usize].exact.is_none()).then(|| &intervals[i as usize]);
        let id = match (open(x.interval), open(other)) {
            (Some(g), Some(h)) if h.hi - h.lo > g.hi - g.lo => other,
            (Some(_), _) => x.interval,
            _ => other,
        };
        intervals[id as usize].narrow_one(acc);
    };
    let mut assigned = 0;
    while assigned < n {
        tidy(heap, &intervals, settings);
        let Some(top) = heap.pop() else { break };
        // Which key is the higher is open: the open one is narrowed.
        if let Verdict::Open(other) = versus(heap, &intervals, settings, &top) {
            narrow(&mut intervals, &top, other, acc);
            heap.push(top);
            continue;
        }
        // `top` is the exact run's top: current, or recomputed (once per look and round).
        let fresh = if top.round == assigned {
            top
        } else {
            let r = prep.rep[top.camera][top.setting];
            let id = match this_round[top.camera][r] {
                Some(id) => id,
                None => {
                    intervals.push(acc.gain_interval(top.camera, r));
                    let id = intervals.len() as u32 - 1;
                    this_round[top.camera][r] = Some(id);
                    id
                }
            };
            Candidate {
                gain: intervals[id as usize].hi,
                round: assigned,
                interval: id,
                ..top
            }
        };
        *evaluations += 1;
        let take = loop {
            match versus(heap, &intervals, settings, &fresh) {
                Verdict::Above => break true,
                Verdict::Below => break false,
                Verdict::Open(other) => narrow(&mut intervals, &fresh, other, acc),
            }
        };
        if take {
            acc.add(fresh.camera, fresh.setting);
            settings[fresh.camera] = Some(fresh.setting);
            assigned += 1;
            this_round.iter_mut().flatten().for_each(|g| *g = None);
        } else {
            heap.push(Candidate {
                gain: ends(&intervals, &fresh).1,
                ..fresh
            });
        }
    }
}

fn greedy_search(
    problem: &Problem,
    max_passes: usize,
    bounded: bool,
    scratch: &mut Scratch,
    mode: Mode,
) -> Result<Decision, SearchError> {
    let mut prep = Prepared::new(problem, scratch, mode)?;
    // Where f is submodular, any upper bound on a gain is a lazy key that leaves the greedy's choices as
    // they are (see below); the plain search starts from the same keys, so that the two differ only in
    // the bounds that spare computing gains in the sweeps and the assessment.
    let bound_keys = prep.bounded && prep.submodular;
    prep.bounded &= bounded;
    let n = problem.looks.len();
    let mut evaluations = 0u64;
    let mut acc = Accumulator::new(problem, &prep);
    let mut heap = BinaryHeap::new();
    // Each setting starts with its gain on the empty set, or (f submodular) with a bound on it that needs
    // no logarithm per cell, its gain computed when the bound reaches the top of the queue: every key
    // bounds its candidate's gain from above, so the gain taken is the largest (the first on ties), as
    // with every gain computed at the start.
    let empty_bounds = bound_keys.then(|| acc.bounds());
    for (camera, looks) in problem.looks.iter().enumerate() {
        let slot_bounds = empty_bounds.as_ref().map(|b| (b, acc.slot_bounds(b, camera)));
        // Settings of one look have one gain (the same computation): computed once, but by the reference.
        let mut gains: Vec<Option<f64>> = vec![None; looks.len()];
        for setting in 0..looks.len() {
            evaluations += 1;
            let (gain, round) = match &slot_bounds {
                Some((b, s)) => (acc.upper_gain(b, s, camera, setting), NOT_COMPUTED),
                None if prep.reference => (problem.total(acc.gain(camera, setting)), 0),
                None => {
                    let r = prep.rep[camera][setting];
                    let g = *gains[r].get_or_insert_with(|| problem.total(acc.gain(camera, r)));
                    (g, 0)
                }
            };
            heap.push(Candidate {
                gain,
                camera,
                setting,
                round,
                interval: NO_INTERVAL,
            });
        }
    }
    let mut settings: Vec<Option<usize>> = vec![None; n];
    let mut assigned = 0;
    if prep.interval {
        lazy_greedy_by_intervals(&mut acc, &mut heap, &mut settings, &mut evaluations);
    }
    // This round's gains, or bounds on them, per camera per representative look (the same look has the
    // same gain).
    let mut this_round: Vec<Vec<Option<Result<f64, f64>>>> =
        problem.looks.iter().map(|l| vec![None; l.len()]).collect();
    while !prep.interval && assigned < n {
        let Some(top) = heap.pop() else { break };
        if settings[top.camera].is_some() {
            continue;
        }
        // The settings of cameras already set are out of the running.
        while heap.peek().is_some_and(|next| settings[next.camera].is_some()) {
            heap.pop();
        }
        // A gain computed since the last choice is current (and, at the top, taken): only stale ones are
        // recomputed, unless a bound shows the gain is below the next key (the candidate then goes back
        // with that bound, its gain not computed); the count is the search's exact gains, a current gain
        // counting as its evaluation.
        let fresh = if top.round == assigned {
            top
        } else {
            let r = prep.rep[top.camera][top.setting];
            let beat = heap.peek().map_or(f64::NEG_INFINITY, |next| next.gain);
            let known = &mut this_round[top.camera][r];
            let gain = match *known {
                Some(Ok(g)) => Ok(g),
                Some(Err(bound)) if bound < beat => Err(bound),
                _ if bound_keys => acc.gain_unless_below(top.camera, r, beat),
                _ => Ok(problem.total(acc.gain_with(top.camera, r, true))),
            };
            *known = Some(gain);
            match gain {
                Ok(gain) => Candidate {
                    gain,
                    round: assigned,
                    ..top
                },
                Err(bound) => {
                    heap.push(Candidate {
                        gain: bound,
                        round: NOT_COMPUTED,
                        ..top
                    });
                    continue;
                }
            }
        };
        evaluations += 1;
        if heap.peek().is_none_or(|next| fresh >= *next) {
            acc.add(fresh.camera, fresh.setting);
            settings[fresh.camera] = Some(fresh.setting);
            assigned += 1;
            this_round.iter_mut().flatten().for_each(|g| *g = None);
        } else {
            heap.push(fresh);
        }
    }
    let mut settings: Vec<usize> = settings.into_iter().map(|s| s.unwrap_or(0)).collect();

    // A camera's sweep from the same joint setting as its last is that sweep again: it is kept, and
    // counted as the evaluations it made.
    let mut sweeps: Vec<Option<Sweep>> = vec![None; n];
    // Where the searches decide by intervals, the looks of every camera's setting are kept as the
    // settings change (`whole`), and a sweep's other cameras are that set with the cells and targets its
    // camera's setting sees refolded without it ([`Accumulator::refold`]: a zoomed-in setting sees a part
    // of the cells), not every other camera added anew. Elsewhere (and in the reference) they are built
    // as before: the cameras before it, added as the sweeps need them, then the ones after (where no
    // target folds looks in, the refold was not measured faster).
    let refolds = prep.interval;
    let mut whole = Accumulator::new(problem, &prep);
    whole.defer_terms = true;
    if refolds {
        for (c, &a) in settings.iter().enumerate() {
            whole.add(c, a);
        }
        whole.settle_terms();
    }
    whole.defer_terms = false;
    let mut marks = RefoldMarks::default();
    for _ in 0..max_passes {
        let mut changed = false;
        let mut before = Accumulator::new(problem, &prep);
        let mut cameras_before = 0;
        for c in 0..n {
            if sweeps[c].as_ref().is_none_or(|s| s.settings != settings) {
                // The former sweep's buffers take the whole set (no fresh pages for its cells).
                let start = if refolds { &mut whole } else { &mut before };
                if !refolds {
                    for (c2, &a2) in settings.iter().enumerate().take(c).skip(cameras_before) {
                        start.add(c2, a2);
                    }
                    cameras_before = c;
                }
                let mut others = match sweeps[c].take() {
                    Some(old) => {
                        let mut acc = old.others_acc;
                        acc.clone_from(start);
                        acc
                    }
                    None => start.clone(),
                };
                sweeps[c] = Some(if refolds {
                    others.refold(&settings, Some(c), &[(c, settings[c])], &mut marks);
                    Sweep::of_others(others, &settings, c)
                } else {
                    Sweep::after(others, &settings, c)
                });
            }
            let sweep = sweeps[c].as_mut().expect("swept");
            if prep.interval {
                evaluations += problem.looks[c].len() as u64;
                let best = ascend_by_intervals(sweep, settings[c]);
                if best != settings[c] {
                    let before = std::mem::replace(&mut settings[c], best);
                    whole.refold(&settings, None, &[(c, before), (c, best)], &mut marks);
                    changed = true;
                }
                continue;
            }
            let mut best = (sweep.gain(settings[c]), settings[c]);
            evaluations += 1;
            for a in 0..problem.looks[c].len() {
                if a == settings[c] {
                    continue;
                }
                evaluations += 1;
                // A strict improvement beyond rounding, so that ascent ends; a setting whose bound is not
                // one is not computed (its gain is at most its bound).
                let threshold = best.0 + 1e-12 * best.0.abs().max(1.0);
                if sweep.upper(a) <= threshold {
                    continue;
                }
                if let Ok(g) = sweep.gain_unless_below(a, threshold) {
                    if g > threshold {
                        best = (g, a);
                    }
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
    let mut d = assess_prepared(problem, &prep, &settings, &mut sweeps);
    d.evaluations += evaluations;
    drop((sweeps, acc, whole));
    prep.recycle(scratch);
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::information::cell_information;

    /// A gain interval brackets an enumerated target (its subsets summed in [`subsets_sum`]) without
    /// summing them, holds the gain, and resolves to the gain's bits, also once the target has more looks
    /// (as a lazy key from an earlier round does).
    #[test]
    fn enumerated_targets_are_bracketed_and_resolve_to_the_gain() {
        let looks = (0..7)
            .map(|c| {
                let information = Matrix4::from_diagonal(&nalgebra::Vector4::new(
                    40.0 * (c + 1) as f64,
                    25.0 + 5.0 * c as f64,
                    1.0,
                    0.5,
                ));
                vec![Look {
                    targets: vec![TargetLook {
                        target: 0,
                        w: 0.55 + 0.06 * c as f64,
                        information,
                    }],
                    cells: Vec::new(),
                    bonus_nats: 0.0,
                }]
            })
            .collect();
        let problem = Problem {
            targets: vec![Matrix4::identity() * 0.02],
            cells: Vec::new(),
            looks,
            objective: Objective::Exact,
            weight_targets: 1.0,
            weight_exploration: 1.0,
            exact_max_cameras: 10,
            false_alarm_per_cell: 0.0,
            layout: None,
        };
        let prep = Prepared::new(&problem, &mut Scratch::default(), Mode::EXACT).expect("the priors are definite");
        let mut acc = Accumulator::new(&problem, &prep);
        for c in 0..5 {
            acc.add(c, 0);
        }
        assert!(acc.subsets[0].as_ref().is_some_and(|s| s.len() >= ENUMERATED_BRACKETED));
        let mut interval = acc.gain_interval(5, 0);
        assert!(interval.exact.is_none(), "the target is bracketed");
        let gain = problem.total(acc.gain_with(5, 0, true));
        assert!(
            interval.lo <= gain && gain <= interval.hi,
            "{} <= {gain} <= {}",
            interval.lo,
            interval.hi
        );
        assert_eq!(acc.resolve(&interval).to_bits(), gain.to_bits());
        acc.add(6, 0);
        assert_eq!(acc.resolve(&interval).to_bits(), gain.to_bits());
        while interval.exact.is_none() {
            interval.narrow_one(&acc);
        }
        assert_eq!(interval.exact.map(f64::to_bits), Some(gain.to_bits()));
    }

    /// The one-logarithm form of eq. (10) is the four-logarithm one, to rounding, over existence and miss
    /// chances from 0 to 1 (ln m given as the sum of the looks' ln(1 − p_d), as `Accumulator::add` keeps it).
    #[test]
    fn cell_term_is_eq_10() {
        let ps: [f64; 8] = [0.0, 1e-9, 0.01, 0.15, 0.5, 0.9, 1.0 - 1e-9, 1.0];
        let looks: [f64; 8] = [0.0, 1e-6, 0.05, 0.3, 0.5, 0.9, 0.999, 1.0];
        for &p in &ps {
            let p_log_p = if p > 0.0 { p * p.ln() } else { 0.0 };
            for &first in &looks {
                for &second in &looks {
                    let miss = (1.0 - first) * (1.0 - second);
                    let log_miss = (1.0 - first).ln() + (1.0 - second).ln();
                    let fast = cell_term(p, p_log_p, miss, log_miss);
                    let four = cell_information(p, 1.0 - miss);
                    assert!(
                        (fast - four).abs() <= 1e-14 * (1.0 + four),
                        "p {p}, looks {first} and {second}: {fast} vs {four}"
                    );
                }
            }
        }
    }
}
