//! Workloads of the benchmarks (`argus bench`): records shaped like the pipeline's, made deterministically.

use crate::log::record::Record;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The benchmark's record: a detection-like message of about 200 bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BenchRecord {
    /// Data time, ns.
    pub t_ns: u64,
    pub camera_id: String,
    pub track_id: u64,
    /// Box left, top, width, height in pixels.
    pub box_in_image: [f64; 4],
    /// Foot point on the ground plane, metres.
    pub point_in_world: [f64; 2],
    pub class_id: u32,
    /// Detector confidence in [0, 1].
    pub score: f64,
}

impl Record for BenchRecord {
    const SCHEMA_NAME: &'static str = "argus.BenchRecord";
    fn examples() -> Vec<Self> {
        vec![record(7)]
    }
}

/// The `i`-th record of the log benchmark.
pub fn record(i: u64) -> BenchRecord {
    // A cheap deterministic scramble, so that numbers have realistic digit counts.
    let h = i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let u = |k: u32| ((h >> k) & 0xFFFF) as f64 / 65536.0;
    BenchRecord {
        t_ns: i * 40_000_000,
        camera_id: format!("cam_{:03}", i % 100),
        track_id: i / 7,
        box_in_image: [1920.0 * u(0), 1080.0 * u(8), 20.0 + 200.0 * u(16), 40.0 + 400.0 * u(24)],
        point_in_world: [100.0 * u(32) - 50.0, 100.0 * u(40) - 50.0],
        class_id: (h % 5) as u32,
        score: u(48),
    }
}

/// A site's decision problem: `cameras` PTZ cameras in groups of `group` (the last group takes what is
/// left), each group over its own area with its share of the targets and the cells, as
/// [`replay_problem`] makes one area (seed `seed + group index`); cameras of different groups share
/// nothing, so the groups are the components of the camera–target–cell graph.
pub fn replay_site_problem(
    cameras: usize,
    group: usize,
    settings: usize,
    targets: usize,
    cells: usize,
    seed: u64,
) -> crate::replay::search::Problem {
    let group = group.max(1);
    let groups = cameras.div_ceil(group).max(1);
    let mut site: Option<crate::replay::search::Problem> = None;
    for g in 0..groups {
        let in_group = group.min(cameras - g * group);
        let mut area = replay_problem(in_group, settings, targets / groups, cells / groups, seed + g as u64);
        let Some(all) = site.as_mut() else {
            site = Some(area);
            continue;
        };
        let (target_base, cell_base) = (all.targets.len(), all.cells.len());
        for look in area.looks.iter_mut().flatten() {
            look.targets.iter_mut().for_each(|t| t.target += target_base);
            look.cells.iter_mut().for_each(|c| c.0 += cell_base);
        }
        all.targets.append(&mut area.targets);
        all.cells.append(&mut area.cells);
        all.looks.append(&mut area.looks);
    }
    site.expect("at least one group")
}

/// A decision problem of the replay's controller shaped like a real one, made deterministically from
/// `seed`: targets and grid cells spread over a unit square; each camera a fixed viewpoint (its own
/// measurement direction) whose settings are windows of side 1/z at zoom levels 1 … 12 (geometric) and
/// random centres; a target's visibility the Gaussian mass of its position inside the window; its
/// information z²·J_c; a cell's detection chance logistic in the zoomed apparent height.
pub fn replay_problem(
    cameras: usize,
    settings: usize,
    targets: usize,
    cells: usize,
    seed: u64,
) -> crate::replay::search::Problem {
    use crate::replay::camera::normal_cdf;
    use crate::replay::search::{Look, Problem, TargetLook};
    use nalgebra::{Matrix2x4, Matrix4, Vector4};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let side = (cells as f64).sqrt().ceil().max(1.0) as usize;
    let cell_xy: Vec<[f64; 2]> = (0..cells)
        .map(|k| {
            [
                ((k % side) as f64 + 0.5) / side as f64,
                ((k / side) as f64 + 0.5) / side as f64,
            ]
        })
        .collect();
    let target_xy: Vec<[f64; 2]> = (0..targets).map(|_| [rng.random(), rng.random()]).collect();
    let target_sd: Vec<f64> = (0..targets).map(|_| rng.random_range(0.005..0.05)).collect();
    let priors: Vec<Matrix4<f64>> = target_sd
        .iter()
        .map(|&sd| {
            let a = Matrix4::from_fn(|_, _| rng.random_range(-0.3..0.3)) * sd;
            a * a.transpose() + Matrix4::from_diagonal(&Vector4::new(sd * sd, sd * sd, 0.04, 0.04))
        })
        .collect();
    let zoom_levels = 12usize;
    let looks = (0..cameras)
        .map(|_| {
            // This camera's measurement direction (px per metre) and the apparent height at zoom 1.
            let h = Matrix2x4::new(
                rng.random_range(500.0..1500.0),
                rng.random_range(-300.0..300.0),
                0.0,
                0.0,
                rng.random_range(-300.0..300.0),
                rng.random_range(300.0..1000.0),
                0.0,
                0.0,
            );
            let base_j = h.transpose() * h;
            let height_px = rng.random_range(30.0..90.0);
            (0..settings)
                .map(|a| {
                    let zoom = 12f64.powf((a % zoom_levels) as f64 / (zoom_levels - 1) as f64);
                    let half = 0.5 / zoom;
                    let centre = if a % zoom_levels == 0 {
                        [0.5, 0.5]
                    } else {
                        [rng.random_range(half..1.0 - half), rng.random_range(half..1.0 - half)]
                    };
                    let inside = |p: [f64; 2], sd: f64| {
                        (0..2)
                            .map(|i| {
                                let d = p[i] - centre[i];
                                normal_cdf((half - d) / sd) - normal_cdf((-half - d) / sd)
                            })
                            .product::<f64>()
                    };
                    let targets = target_xy
                        .iter()
                        .enumerate()
                        .filter_map(|(i, &p)| {
                            let w = inside(p, target_sd[i]);
                            (w > 1e-12).then(|| TargetLook {
                                target: i,
                                w,
                                information: base_j * (zoom * zoom),
                            })
                        })
                        .collect();
                    let pd = 1.0 / (1.0 + (-(height_px * zoom - 120.0) / 20.0f64).exp());
                    let cells = cell_xy
                        .iter()
                        .enumerate()
                        .filter(|(_, p)| (p[0] - centre[0]).abs() <= half && (p[1] - centre[1]).abs() <= half)
                        .map(|(k, _)| (k, pd))
                        .collect();
                    Look {
                        targets,
                        cells,
                        bonus_nats: 0.0,
                    }
                })
                .collect()
        })
        .collect();
    Problem {
        targets: priors,
        cells: (0..cells).map(|_| rng.random_range(0.0..0.3)).collect(),
        looks,
        objective: crate::replay::Objective::Exact,
        weight_targets: 1.0,
        weight_exploration: 1.0,
        exact_max_cameras: 10,
        false_alarm_per_cell: 0.0,
        layout: None,
    }
}

/// The scores of `flow::random::tracklet_graph` (window 50, seed 1) in tracklet form, for `argus bench
/// associate --random`: tracklet i starts at i/n of `span_min` and lasts a second, its costs and links those
/// of the random network.
pub fn random_scores(
    tracklets: usize,
    links_per_tracklet: usize,
    span_min: f64,
) -> (Vec<crate::score::TrackletScore>, Vec<crate::score::LinkScore>) {
    use crate::flow::random::{tracklet_graph, RandomParams};
    use crate::score::{LinkKind, LinkScore, LinkTerms, TrackletScore};
    let network = tracklet_graph(RandomParams {
        tracklets,
        links_per_tracklet,
        window: 50,
        seed: 1,
    });
    let arcs = network.graph().arcs();
    let step_ns = ((span_min * 60e9) / tracklets.max(1) as f64).round().max(1.0) as u64;
    let scores: Vec<TrackletScore> = (0..tracklets)
        .map(|i| {
            let (entry, detection, exit) = (arcs[3 * i].cost, arcs[3 * i + 1].cost, arcs[3 * i + 2].cost);
            let beta = 1.0 / (1.0 + (-detection).exp());
            TrackletScore {
                tracklet_id: format!("cam_{}/{}/0", i % 100, i as u64 * step_ns),
                camera_id: format!("cam_{}", i % 100),
                start_ns: i as u64 * step_ns,
                end_ns: i as u64 * step_ns + 1_000_000_000,
                start_point_in_world_m: Some([i as f64, 0.0]),
                end_point_in_world_m: Some([i as f64 + 10.0, 0.0]),
                p_entry: (-entry).exp(),
                p_exit: (-exit).exp(),
                miss_rate: beta,
                entry_cost: entry,
                detection_cost: detection,
                exit_cost: exit,
            }
        })
        .collect();
    let links: Vec<LinkScore> = arcs[3 * tracklets..]
        .iter()
        .map(|a| {
            let from = &scores[network.tracklet_of(a.tail).expect("a link leaves a tracklet") as usize];
            let to = &scores[network.tracklet_of(a.head).expect("a link enters a tracklet") as usize];
            LinkScore {
                from_tracklet_id: from.tracklet_id.clone(),
                to_tracklet_id: to.tracklet_id.clone(),
                from_camera_id: from.camera_id.clone(),
                to_camera_id: to.camera_id.clone(),
                kind: LinkKind::Network,
                gap_s: (to.start_ns as f64 - from.end_ns as f64) / 1e9,
                terms: LinkTerms {
                    time: Some(-a.cost),
                    ..LinkTerms::default()
                },
                log_likelihood_ratio: -a.cost,
                p_link: (-a.cost).exp(),
                cost: a.cost,
            }
        })
        .collect();
    (scores, links)
}
