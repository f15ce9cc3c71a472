//! The dual-number derivatives of every shape pair against central finite differences
//! (argmin-style, proptest): the signed distance `phi`, the unit normal and both witness points,
//! as functions of the two poses, evaluated through the generic `Real` scalar with `f64` (for the
//! differences) and with `Dual<12>` (one lane per pose parameter).
//!
//! A pose has 6 parameters `[rx, ry, rz, x, y, z]`: rotation `Rz(rz) Ry(ry) Rx(rx)` and position.
//! The pairs: sphere-sphere, sphere-box and box-sphere (a 3D box and a planar prism with an
//! infinite half-extent), sphere-capsule and capsule-sphere, capsule-capsule. Every other pair
//! (box-box, box-capsule) is unsupported, which the last test checks.
//!
//! The closest-point maps are only piecewise smooth, so every state is drawn away from the
//! places where they are not differentiable, by a margin far above the difference step 1e-6:
//! - the witness points must be apart (`|p_a - p_b + ...|`: the core distance, e.g. between
//!   sphere centres or from a sphere centre to a capsule's segment, is at least 0.05), since the
//!   normal is undefined where it vanishes;
//! - sphere-box: the sphere centre is drawn in the box frame, each finite coordinate at least 0.03
//!   from the face planes `|l_k| = half_k` (where the nearest feature changes: face, edge, corner,
//!   and from outside to inside); inside, the two nearest faces differ in depth by at least 0.03
//!   (off the medial surface where the normal jumps);
//! - sphere-capsule: the centre's coordinate along the axis is at least 0.03 from the ends
//!   `+-half_length` (cap/side switch);
//! - capsule-capsule: the axes are at least 15 degrees from parallel (where the closest points
//!   are not unique), and every clamping decision of the segment-segment closest points (the
//!   unclamped parameters against 0 and 1) is at least 0.03 from its threshold.

mod common;

use contactplan::geometry::{pair_supported, signed_distance};
use contactplan::math::{Dual, Pose, V3};
use contactplan::model::Shape;
use proptest::prelude::*;

const N: usize = common::PAIR_PARAMS;
type D = Dual<N>;
const MARGIN: f64 = 0.03;

use common::{pair_outputs as outputs, pose};

const NAMES: [&str; 10] = ["phi", "n.x", "n.y", "n.z", "p_a.x", "p_a.y", "p_a.z", "p_b.x", "p_b.y", "p_b.z"];

/// Checks the dual derivatives of the pair (in both orders) against central differences.
fn check_pair(a: &Shape, b: &Shape, p: [f64; N]) -> Result<(), TestCaseError> {
    let swapped: [f64; N] = std::array::from_fn(|i| p[(i + 6) % N]);
    check_order(a, b, p)?;
    check_order(b, a, swapped)
}

fn check_order(a: &Shape, b: &Shape, p: [f64; N]) -> Result<(), TestCaseError> {
    let pd: [D; N] = std::array::from_fn(|i| Dual::var(p[i], i));
    let dual = outputs(a, b, &pd);
    let value = outputs(a, b, &p);
    // Unit normal and p_a - p_b = phi n (the module's convention), at the value.
    let nn = value[1] * value[1] + value[2] * value[2] + value[3] * value[3];
    prop_assert!((nn - 1.0).abs() < 1e-12, "normal not unit: {nn}");
    for k in 0..3 {
        prop_assert!((value[4 + k] - value[7 + k] - value[0] * value[1 + k]).abs() < 1e-12);
    }
    let e = 1e-6;
    for i in 0..N {
        let (mut pp, mut pm) = (p, p);
        pp[i] += e;
        pm[i] -= e;
        let (fp, fm) = (outputs(a, b, &pp), outputs(a, b, &pm));
        for k in 0..10 {
            prop_assert!((dual[k].v - value[k]).abs() <= 1e-12 * (1.0 + value[k].abs()));
            let fd = (fp[k] - fm[k]) / (2.0 * e);
            let an = dual[k].d[i];
            prop_assert!(
                (an - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "{} {} / d p[{i}]: dual {an}, differences {fd} at {p:?}",
                a.type_name(),
                NAMES[k]
            );
        }
    }
    Ok(())
}

/// The 12 parameters with shape A placed so that its centre is `local` in B's frame.
fn place_in_frame_of_b(rot_a: [f64; 3], local: [f64; 3], pose_b: [f64; 6]) -> [f64; N] {
    let c = pose::<f64>(&pose_b).apply(&V3::cst(local));
    let mut p = [0.0; N];
    p[..3].copy_from_slice(&rot_a);
    p[3..6].copy_from_slice(&c.re());
    p[6..].copy_from_slice(&pose_b);
    p
}

fn angles() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-3.0f64..3.0)
}

fn pose_params() -> impl Strategy<Value = [f64; 6]> {
    (angles(), prop::array::uniform3(-1.0f64..1.0)).prop_map(|(r, x)| [r[0], r[1], r[2], x[0], x[1], x[2]])
}

/// Segment ends `p0`, `p0 + d` of a capsule's core (as in the geometry module).
fn core(p: &[f64], half_length: f64) -> (V3<f64>, V3<f64>) {
    let pose = pose::<f64>(p);
    let p0 = pose.apply(&V3::cst([-half_length, 0.0, 0.0]));
    (p0, pose.apply(&V3::cst([half_length, 0.0, 0.0])) - p0)
}

/// Distance of every clamping decision of the segment-segment closest points from its threshold
/// (in segment fractions), the sine of the angle between the segments, the core distance and the
/// closest parameters `(s, t)`.
fn capsule_margins(p1: V3<f64>, d1: V3<f64>, p2: V3<f64>, d2: V3<f64>) -> (f64, f64, f64, [f64; 2]) {
    let r = p1 - p2;
    let (a, e, f, c, b) = (d1.norm2(), d2.norm2(), d2.dot(&r), d1.dot(&r), d1.dot(&d2));
    let denom = a * e - b * b;
    let sin = (denom / (a * e)).max(0.0).sqrt();
    let near = |x: f64| f64::min(x.abs(), (x - 1.0).abs());
    let s0 = (b * f - c * e) / denom;
    let mut m = near(s0);
    let s = s0.clamp(0.0, 1.0);
    let t0 = (b * s + f) / e;
    m = m.min(near(t0));
    let (s, t) = if t0 < 0.0 {
        let s1 = -c / a;
        m = m.min(near(s1));
        (s1.clamp(0.0, 1.0), 0.0)
    } else if t0 > 1.0 {
        let s1 = (b - c) / a;
        m = m.min(near(s1));
        (s1.clamp(0.0, 1.0), 1.0)
    } else {
        (s, t0)
    };
    let dist = ((p1 + d1.scale(s)) - (p2 + d2.scale(t))).norm();
    (m, sin, dist, [s, t])
}

const BOX_3D: [f64; 3] = [0.5, 0.3, 0.4];
const PRISM: [f64; 3] = [0.5, 0.3, f64::INFINITY];

/// Whether a point at `l` in the box frame is away from the box's non-smooth set.
fn away_from_box_edges(l: [f64; 3], half: [f64; 3]) -> bool {
    let finite: Vec<usize> = (0..3).filter(|&k| half[k].is_finite()).collect();
    if finite.iter().any(|&k| (l[k].abs() - half[k]).abs() < MARGIN) {
        return false;
    }
    let inside = finite.iter().all(|&k| l[k].abs() < half[k]);
    if inside {
        let mut depths: Vec<f64> = finite.iter().map(|&k| half[k] - l[k].abs()).collect();
        depths.sort_by(f64::total_cmp);
        return depths[1] - depths[0] >= MARGIN;
    }
    // Outside: the closest point on the box is at least MARGIN away (one coordinate is beyond).
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, max_global_rejects: 20_000, ..ProptestConfig::default() })]

    #[test]
    fn sphere_sphere_derivatives(pa in pose_params(), pb in pose_params(), ra in 0.05f64..0.4, rb in 0.05f64..0.4) {
        let p: [f64; N] = std::array::from_fn(|i| if i < 6 { pa[i] } else { pb[i - 6] });
        let gap = V3::<f64>::cst([pa[3] - pb[3], pa[4] - pb[4], pa[5] - pb[5]]).norm();
        prop_assume!(gap > 0.05);
        check_pair(&Shape::Sphere { radius: ra }, &Shape::Sphere { radius: rb }, p)?;
    }

    #[test]
    fn sphere_box_derivatives(
        rot in angles(),
        l in prop::array::uniform3(-1.0f64..1.0),
        pb in pose_params(),
        r in 0.05f64..0.3,
        prism in any::<bool>(),
    ) {
        let half = if prism { PRISM } else { BOX_3D };
        prop_assume!(away_from_box_edges(l, half));
        let p = place_in_frame_of_b(rot, l, pb);
        check_pair(&Shape::Sphere { radius: r }, &Shape::Box { half }, p)?;
    }

    #[test]
    fn sphere_capsule_derivatives(
        rot in angles(),
        l in prop::array::uniform3(-1.0f64..1.0),
        pb in pose_params(),
        r in 0.05f64..0.3,
        rc in 0.05f64..0.3,
        half_length in 0.1f64..0.6,
    ) {
        prop_assume!((l[0].abs() - half_length).abs() >= MARGIN);
        let axial = l[0].clamp(-half_length, half_length);
        let core_distance = ((l[0] - axial).powi(2) + l[1] * l[1] + l[2] * l[2]).sqrt();
        prop_assume!(core_distance > 0.05);
        let p = place_in_frame_of_b(rot, l, pb);
        check_pair(&Shape::Sphere { radius: r }, &Shape::Capsule { radius: rc, half_length }, p)?;
    }

    #[test]
    fn capsule_capsule_derivatives(
        pa in pose_params(),
        pb in pose_params(),
        (ra, rb) in (0.05f64..0.3, 0.05f64..0.3),
        (la, lb) in (0.1f64..0.6, 0.1f64..0.6),
    ) {
        let p: [f64; N] = std::array::from_fn(|i| if i < 6 { pa[i] } else { pb[i - 6] });
        let ((a0, da), (b0, db)) = (core(&pa, la), core(&pb, lb));
        let (m, sin, dist, _) = capsule_margins(a0, da, b0, db);
        prop_assume!(sin > 15f64.to_radians().sin() && m >= MARGIN && dist > 0.05);
        // In the other order the decisions are taken on the other segment: check it too.
        let (m2, ..) = capsule_margins(b0, db, a0, da);
        prop_assume!(m2 >= MARGIN);
        check_pair(
            &Shape::Capsule { radius: ra, half_length: la },
            &Shape::Capsule { radius: rb, half_length: lb },
            p,
        )?;
    }
}

#[test]
fn capsule_pairs_are_exercised_at_interior_and_end_points() {
    // Not left to chance: one state with both closest points inside the segments (crossing
    // capsules, B above A) and one with an end of B against the side of A, each with its
    // derivatives checked.
    let capsule = Shape::Capsule { radius: 0.1, half_length: 0.5 };
    let crossing = [0.3, 0.1, -0.2, 0.0, 0.0, 0.0, 0.2, 0.1, 1.6, 0.1, 0.05, 0.5];
    let ((a0, da), (b0, db)) = (core(&crossing[..6], 0.5), core(&crossing[6..], 0.5));
    let (m, sin, _, [s, t]) = capsule_margins(a0, da, b0, db);
    assert!(m >= MARGIN && sin > 0.5, "{m} {sin}");
    assert!(s > 0.1 && s < 0.9 && t > 0.1 && t < 0.9, "{s} {t}");
    check_pair(&capsule, &capsule, crossing).unwrap();
    // B's segment along y from 0.3 to 1.3 at x = 0.1, z = 0.02; A's along x.
    let end_on_side = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.1, 0.8, 0.02];
    let sd = signed_distance(
        &capsule,
        &pose(&end_on_side[..6]),
        &capsule,
        &pose(&end_on_side[6..]),
        [0.0, 0.0, 1.0],
    );
    assert!((sd.phi - (0.3f64.hypot(0.02) - 0.2)).abs() < 1e-12, "{}", sd.phi);
    let ((a0, da), (b0, db)) = (core(&end_on_side[..6], 0.5), core(&end_on_side[6..], 0.5));
    let (m, _, _, [s, t]) = capsule_margins(a0, da, b0, db);
    assert!(m >= MARGIN && (s - 0.6).abs() < 1e-12 && t.abs() < 1e-12, "{m} {s} {t}");
    check_pair(&capsule, &capsule, end_on_side).unwrap();
}

#[test]
fn unsupported_pairs_are_named_and_infinitely_far() {
    let (bx, cap) = (Shape::Box { half: BOX_3D }, Shape::Capsule { radius: 0.1, half_length: 0.5 });
    for (a, b) in [(&bx, &bx), (&bx, &cap), (&cap, &bx)] {
        assert!(!pair_supported(a, b));
        let sd = signed_distance::<f64>(a, &Pose::identity(), b, &Pose::identity(), [0.0, 0.0, 1.0]);
        assert_eq!(sd.phi, f64::INFINITY);
    }
    let sphere = Shape::Sphere { radius: 0.1 };
    for (a, b) in [(&sphere, &sphere), (&sphere, &bx), (&cap, &sphere), (&cap, &cap)] {
        assert!(pair_supported(a, b) && pair_supported(b, a));
    }
}
