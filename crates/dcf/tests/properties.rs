//! Properties: finite output for finite input, obstacles never attract, frame
//! conversions round-trip.
use dcf::acceleration::ObstacleTerms;
use dcf::control::{Guard, a_obs};
use dcf::frames::*;
use dcf::{
    Circle, Guidance, GuidanceParams, MeasuredState, Obstacle, Polygon, SpeedCmd, Vec2, YawLaw,
};
use proptest::prelude::*;

fn coord() -> impl Strategy<Value = f64> {
    -100.0..100.0f64
}

fn point() -> impl Strategy<Value = Vec2> {
    (coord(), coord()).prop_map(|(x, y)| Vec2::new(x, y))
}

/// A circle or a random convex polygon (regular n-gon, scaled and rotated).
fn obstacle() -> impl Strategy<Value = Obstacle> {
    prop_oneof![
        (point(), 0.1..10.0f64).prop_map(|(c, r)| Obstacle::Circle(Circle::new(c, r).unwrap())),
        (point(), 0.2..8.0f64, 3usize..8, 0.0..6.3f64, any::<bool>()).prop_map(
            |(c, r, n, rot, cw)| {
                let mut vs: Vec<Vec2> = (0..n)
                    .map(|k| {
                        let a = rot + k as f64 * std::f64::consts::TAU / n as f64;
                        c + Vec2::new(a.cos(), a.sin()) * r
                    })
                    .collect();
                if cw {
                    vs.reverse();
                }
                Obstacle::Polygon(Polygon::new(vs).unwrap())
            }
        ),
    ]
}

/// A position: anywhere, on/inside an obstacle (its location or a vertex), or at the way-point.
fn position_near(obs: &[Obstacle], wp: Vec2, pick: usize, kind: u8, free: Vec2) -> Vec2 {
    match (kind, obs.get(pick % obs.len().max(1))) {
        (0, Some(o)) => o.location(),
        (1, Some(Obstacle::Polygon(p))) => p.vertices()[pick % p.vertices().len()],
        (1, Some(Obstacle::Circle(c))) => c.center + Vec2::new(c.radius, 0.0),
        (2, _) => wp,
        _ => free,
    }
}

fn all_finite(c: &dcf::Command) -> bool {
    [
        c.speed,
        c.yaw_rate,
        c.heading,
        c.velocity.x,
        c.velocity.y,
        c.a_sigma.x,
        c.a_sigma.y,
    ]
    .iter()
    .all(|v| v.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn guidance_output_is_finite(
        obs in prop::collection::vec(obstacle(), 0..6),
        wp in point(),
        free in point(),
        pick in 0usize..100,
        kind in 0u8..4,
        heading in -20.0..20.0f64,
        speed in 0.0..2.0f64,
        accel in -1.0..1.0f64,
        yaw_rate in -1.0..1.0f64,
        others in prop::collection::vec(point(), 0..3),
        robust in any::<bool>(),
        literal in any::<bool>(),
        proj in any::<bool>(),
        opts in any::<(bool, bool, bool)>(),
        a_s in 0.0..20.0f64,
        a_r in -1.0..20.0f64,
    ) {
        let mut p = if robust { GuidanceParams::robust() } else { GuidanceParams::paper() };
        p.a_s = a_s;
        p.a_r = a_r;
        p.yaw_law = if literal { YawLaw::Literal } else { YawLaw::Hfb };
        p.speed_cmd = if proj { SpeedCmd::Proj } else { SpeedCmd::Norm };
        (p.rotor_cutoff, p.anti_windup, p.turn_in_place) = opts;
        let x = position_near(&obs, wp, pick, kind, free);
        let mut g = Guidance::new(p, vec![wp, free], heading).unwrap();
        let st = MeasuredState { position: x, heading, speed, accel, yaw_rate };
        // Other vehicles may sit exactly on the vehicle too.
        let mut others = others;
        others.push(x);
        for _ in 0..3 {
            let c = g.step(&st, obs.iter(), others.iter().copied());
            prop_assert!(all_finite(&c), "non-finite command {:?}", c);
        }
    }

    #[test]
    fn robust_commands_respect_the_dynamics_limits(
        obs in prop::collection::vec(obstacle(), 0..6),
        wp in point(),
        states in prop::collection::vec((point(), -10.0..10.0f64, 0.0..1.6f64, -0.7..0.7f64), 1..20),
    ) {
        let p = GuidanceParams::robust();
        let lim = p.limits;
        let mut g = Guidance::new(p, vec![wp], 0.0).unwrap();
        for (x, heading, speed, yaw_rate) in states {
            let st = MeasuredState { position: x, heading, speed, accel: 0.0, yaw_rate };
            let c = g.step(&st, obs.iter(), std::iter::empty());
            prop_assert!(all_finite(&c));
            prop_assert!((0.0..=lim.v_max).contains(&c.speed));
            prop_assert!(c.yaw_rate.abs() <= lim.w_max);
            // never faster than the yaw-acceleration limit can stop the turn (the yaw lag
            // saturates the rate of change itself): |ω| ≤ √(2·f·α_max·π)
            let stop = (2.0 * p.robust.yaw_brake_frac * lim.alpha_max * std::f64::consts::PI).sqrt();
            prop_assert!(c.yaw_rate.abs() <= stop * (1.0 + 1e-12));
        }
    }

    #[test]
    fn obstacles_never_attract(o in obstacle(), x in point(), wp in point(), a_s in 0.0..20.0f64, a_r in 0.0..20.0f64, margin in 0.0..2.0f64, cutoff in any::<bool>()) {
        let c = o.contact(x);
        let terms = ObstacleTerms { a_s, a_r, guard: Guard::default(), rotor_cutoff: cutoff, margin };
        let (stator, rotor) = terms.terms(x, o.location(), c, wp);
        // â points from the vehicle to the obstacle (outward push inside): the
        // stator term never has a component toward it, the rotor none at all.
        prop_assert!(stator.dot(&c.a_hat) <= 0.0);
        prop_assert!(rotor.dot(&c.a_hat).abs() <= 1e-9 * rotor.norm().max(1.0));
        prop_assert!(a_obs(c.d, a_s, Guard::default()) <= 0.0);
        // Outside the obstacle, its field pushes away from the closest point.
        if c.d > 0.0 {
            prop_assert!((stator + rotor).dot(&c.a_hat) <= 1e-9);
        }
    }

    #[test]
    fn fast_forms_agree_with_the_equations(x in point(), xi in point(), wp in point(), d in -5.0..30.0f64, a_s in -1.0..25.0f64, a_r in -1.0..25.0f64) {
        use dcf::control::{GuardLogs, a_obs_pair};
        use dcf::rotor::{rho, sin_rho_nonpositive};
        let g = Guard::default();
        let (s, r) = a_obs_pair(d, &GuardLogs::new(a_s, a_r, g));
        prop_assert_eq!(s, a_obs(d, a_s, g));
        prop_assert_eq!(r, a_obs(d, a_r, g));
        let sr = rho(x, xi, wp).sin();
        if sr.abs() > 1e-9 {
            prop_assert_eq!(sin_rho_nonpositive(x, xi, wp), sr <= 0.0);
        }
    }

    #[test]
    fn compass_round_trip(h in -1000.0..1000.0f64) {
        let back = paper_to_compass_deg(compass_deg_to_paper(h));
        prop_assert!((0.0..360.0).contains(&back));
        let diff = (back - h).rem_euclid(360.0);
        prop_assert!(diff.min(360.0 - diff) < 1e-9);
    }

    #[test]
    fn paper_round_trip(phi in -50.0..50.0f64) {
        let back = compass_deg_to_paper(paper_to_compass_deg(phi));
        prop_assert!(wrap(back - phi).abs() < 1e-9);
    }

    #[test]
    fn yaw_rate_round_trip(w in -10.0..10.0f64) {
        prop_assert!((compass_rate_deg_s_to_paper(paper_rate_to_compass_deg_s(w)) - w).abs() < 1e-12);
        // Counter-clockwise in the paper is clockwise-negative in MOOS.
        prop_assert!(w == 0.0 || paper_rate_to_compass_deg_s(w).signum() == -w.signum());
    }

    #[test]
    fn wrap_is_in_range_and_congruent(a in -1e4..1e4f64) {
        let w = wrap(a);
        prop_assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&w));
        let k = (a - w) / std::f64::consts::TAU;
        prop_assert!((k - k.round()).abs() < 1e-6);
    }
}

#[test]
fn compass_conventions() {
    assert!(
        (compass_deg_to_paper(90.0)).abs() < 1e-15,
        "east is 0 in the paper frame"
    );
    assert!((compass_deg_to_paper(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert_eq!(paper_to_compass_deg(std::f64::consts::PI), 270.0);
}
