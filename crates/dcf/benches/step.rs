//! Guidance step time against the number of sensed obstacles; the robust step following a
//! route through a map of them; and planning that route.
use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dcf::{Circle, Guidance, GuidanceParams, MeasuredState, Obstacle, Polygon, Vec2};
use std::hint::black_box;

/// `n` obstacles scattered around the vehicle (2 circles : 1 hexagon, or
/// circles only).
fn obstacles(n: usize, polygons: bool) -> Vec<Obstacle> {
    let mut seed = 0x1234_5678_u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|i| {
            let c = Vec2::new(rnd() * 60.0 - 30.0, rnd() * 60.0 - 30.0);
            if c.norm() < 4.0 {
                return Obstacle::Circle(Circle::new(c + Vec2::new(6.0, 0.0), 1.0).unwrap());
            }
            if polygons && i % 3 == 2 {
                let vs = (0..6)
                    .map(|k| {
                        let a = k as f64 * std::f64::consts::FRAC_PI_3;
                        c + Vec2::new(a.cos(), a.sin()) * 1.5
                    })
                    .collect();
                Obstacle::Polygon(Polygon::new(vs).unwrap())
            } else {
                Obstacle::Circle(Circle::new(c, 0.5 + rnd() * 2.0).unwrap())
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let state = MeasuredState {
        position: Vec2::new(0.3, -0.2),
        heading: 0.4,
        speed: 1.2,
        accel: 0.1,
        yaw_rate: 0.05,
    };
    for (name, params, polygons) in [
        ("paper", GuidanceParams::paper(), true),
        ("paper_circles", GuidanceParams::paper(), false),
        ("robust", GuidanceParams::robust(), true),
    ] {
        let mut group = c.benchmark_group(format!("guidance_step_{name}"));
        for n in [1usize, 10, 100, 1000] {
            let obs = obstacles(n, polygons);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::from_parameter(n), &obs, |b, obs| {
                let mut g = Guidance::new(params, vec![Vec2::new(100.0, 5.0)], 0.4).unwrap();
                b.iter(|| black_box(g.step(black_box(&state), obs.iter(), std::iter::empty())))
            });
        }
        group.finish();
    }
    // The robust step with every obstacle also given as a map, following the route the first
    // step planned, against the same step without a map: each measured step is the second one
    // of a guidance cloned from one that has taken the first (so no sample reaches the stall
    // time of the fixed state above, whose escape plans the route again, 0.4-13 ms).
    // (1000 obstacles close the 60 m square: no route)
    let mut group = c.benchmark_group("guidance_step_robust_map");
    for n in [1usize, 10, 100] {
        let obs = obstacles(n, true);
        group.throughput(Throughput::Elements(n as u64));
        for map in [false, true] {
            let mut g =
                Guidance::new(GuidanceParams::robust(), vec![Vec2::new(100.0, 5.0)], 0.4).unwrap();
            if map {
                g.set_map(obs.clone());
            }
            g.step(&state, obs.iter(), std::iter::empty());
            assert_eq!(g.route().is_some(), map, "a route through {n} obstacles");
            let id = BenchmarkId::new(if map { "route" } else { "none" }, n);
            group.bench_with_input(id, &obs, |b, obs| {
                b.iter_batched_ref(
                    || g.clone(),
                    |g| black_box(g.step(black_box(&state), obs.iter(), std::iter::empty())),
                    BatchSize::SmallInput,
                )
            });
        }
    }
    group.finish();
    // The water column: the robust step as pGuideDCF takes it under water (the depth
    // command for an altitude over the seabed, the depth band filtering the obstacles by their
    // tops, half of which are below the band, then the step on those that count), against the
    // step of the same obstacles at the surface.
    let mut group = c.benchmark_group("guidance_step_column");
    for n in [10usize, 100] {
        let shapes = obstacles(n, true);
        let column: Vec<dcf::ColumnObstacle> = shapes
            .iter()
            .enumerate()
            .map(|(i, o)| dcf::ColumnObstacle {
                shape: o.clone(),
                top: match i % 4 {
                    0 | 1 => Some(9.0 + i as f64 * 0.01),
                    2 => Some(2.0),
                    _ => None,
                },
            })
            .collect();
        group.throughput(Throughput::Elements(n as u64));
        let mut g2 =
            Guidance::new(GuidanceParams::robust(), vec![Vec2::new(100.0, 5.0)], 0.4).unwrap();
        group.bench_with_input(BenchmarkId::new("surface", n), &shapes, |b, obs| {
            b.iter(|| black_box(g2.step(black_box(&state), obs.iter(), std::iter::empty())))
        });
        // the overhead alone: every obstacle reaches the band, so the step sees what the
        // surface step sees, plus the depth command and the filter
        let spanning: Vec<dcf::ColumnObstacle> = shapes
            .iter()
            .map(|o| dcf::ColumnObstacle::spanning(o.clone()))
            .collect();
        for (name, set) in [
            ("depth_band_seabed", &column),
            ("depth_band_all_reach", &spanning),
        ] {
            let mut g3 =
                Guidance::new(GuidanceParams::robust(), vec![Vec2::new(100.0, 5.0)], 0.4).unwrap();
            let mut depth = dcf::DepthCommander::new(dcf::DepthLimits::default());
            let mut k = 0u64;
            group.bench_with_input(BenchmarkId::new(name, n), set, |b, obs| {
                b.iter(|| {
                    k += 1;
                    let altitude = 4.0 + 0.2 * ((k % 7) as f64 - 3.0);
                    let cmd = depth.step(
                        dcf::DepthGoal::Altitude(3.0),
                        Some(black_box(5.0)),
                        Some(black_box(altitude)),
                        0.1,
                    );
                    let band = dcf::DepthBand::for_vehicle(5.0, cmd, 1.0, 2.0);
                    black_box(g3.step(
                        black_box(&state),
                        obs.iter().filter(|o| o.reaches(band)).map(|o| &o.shape),
                        std::iter::empty(),
                    ))
                })
            });
        }
    }
    group.finish();
    // The R³ law's step (dcf::r3) against the 2D law's with the depth band, at a constant
    // depth of 4 m over 20 m of water: the same rocks (a quarter of them below the band, a
    // quarter with room over them, a quarter too near the surface, a quarter full height);
    // the R³ step adds the choice over or round for each rock reaching the band, the vertical
    // channel's field and ceilings, then the 2D step on the rocks gone round.
    let mut group = c.benchmark_group("guidance_step_r3");
    let limits = dcf::DepthLimits::default();
    let r3 = dcf::r3::R3Params::default();
    let goal = Vec2::new(100.0, 5.0);
    for n in [10usize, 100] {
        let shapes = obstacles(n, true);
        let column: Vec<dcf::ColumnObstacle> = shapes
            .iter()
            .enumerate()
            .map(|(i, o)| dcf::ColumnObstacle {
                shape: o.clone(),
                top: match i % 4 {
                    0 => Some(9.0 + i as f64 * 0.01),
                    1 => Some(5.5),
                    2 => Some(2.0),
                    _ => None,
                },
            })
            .collect();
        group.throughput(Throughput::Elements(n as u64));
        let band = dcf::DepthBand::for_vehicle(4.0, 4.0, 1.0, 2.0);
        let mut g2 = Guidance::new(GuidanceParams::robust(), vec![goal], 0.4).unwrap();
        group.bench_with_input(BenchmarkId::new("2d_depth_band", n), &column, |b, obs| {
            b.iter(|| {
                black_box(g2.step(
                    black_box(&state),
                    obs.iter().filter(|o| o.reaches(band)).map(|o| &o.shape),
                    std::iter::empty(),
                ))
            })
        });
        let mut g3 = Guidance::new(GuidanceParams::robust(), vec![goal], 0.4).unwrap();
        let mut vertical = dcf::r3::VerticalChannel::new();
        let mut over: Vec<bool> = Vec::with_capacity(n);
        let mut k = 0u64;
        group.bench_with_input(BenchmarkId::new("r3", n), &column, |b, obs| {
            b.iter(|| {
                k += 1;
                let x = state.position;
                let depth = black_box(4.0 + 0.01 * (k % 3) as f64);
                over.clear();
                over.extend(obs.iter().map(|o| {
                    !o.reaches(band)
                        || dcf::r3::pass_of(&r3, &limits, &o.shape, o.top, x, goal, depth, 4.0)
                            == dcf::r3::Pass::Over
                }));
                let rocks = obs.iter().zip(&over).filter_map(|(o, &ov)| match o.top {
                    Some(t) if ov => Some(dcf::r3::OverRock::new(&o.shape, t, x, goal)),
                    _ => None,
                });
                let z = vertical.step(&r3, &limits, Some(depth), Some(16.0), 4.0, rocks, 0.1);
                black_box(z);
                black_box(
                    g3.step(
                        black_box(&state),
                        obs.iter()
                            .zip(&over)
                            .filter(|(_, o)| !**o)
                            .map(|(o, _)| &o.shape),
                        std::iter::empty(),
                    ),
                )
            })
        });
    }
    group.finish();
    // One plan across the 60 m square of obstacles, as the robust law makes it (0.5 m cells).
    let mut group = c.benchmark_group("route_plan");
    group.sample_size(20);
    for n in [10usize, 100] {
        let obs = obstacles(n, true);
        group.bench_with_input(BenchmarkId::from_parameter(n), &obs, |b, obs| {
            b.iter(|| {
                black_box(dcf::route::shortest_path(
                    obs,
                    Vec2::new(-36.0, 0.0),
                    &[Vec2::new(36.0, 5.0)],
                    1.9 + 0.5 * std::f64::consts::FRAC_1_SQRT_2,
                    0.5,
                    &dcf::route::euclidean,
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
