//! The contact pair set: which geometry pairs the dynamics considers (`[contacts]` rules), their
//! combined friction, the velocity columns each pair's Jacobian can involve, and the check that
//! the geometry layer has a signed-distance routine for every pair.

use super::shape::SUPPORTED_PAIRS;
use super::{Body, ContactsSpec, FieldError, Geometry, Model, Role, check_positive, pair_supported};

/// A pair of geometries that may touch.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactPair {
    /// Geometry A (the normal points from B to A; forces are reported on A).
    pub a: usize,
    /// Geometry B.
    pub b: usize,
    /// Combined friction coefficient (harmonic mean of the two bodies').
    pub mu: f64,
}

/// The contact pairs of the bodies and geometries under the `[contacts]` rules, and the contact
/// detection distance (m; `inf` when unlimited).
pub(super) fn contact_pairs(
    cs: &ContactsSpec,
    bodies: &[Body],
    geometries: &[Geometry],
    chains: &[Vec<usize>],
) -> Result<(Vec<ContactPair>, f64), FieldError> {
    let max_distance = match cs.max_distance {
        Some(d) => {
            check_positive("contacts.max_distance", d)?;
            d
        }
        None => f64::INFINITY,
    };
    let name_known = |n: &str| {
        n == "world" || bodies.iter().any(|b| b.name == n) || geometries.iter().any(|g| g.name == n)
    };
    for (list, key) in [(&cs.exclude, "exclude"), (&cs.include, "include")] {
        for (e, pair) in list.iter().enumerate() {
            for n in pair {
                if !name_known(n) {
                    return Err(FieldError::new(
                        format!("contacts.{key}[{e}]"),
                        n,
                        "no body or geometry with this name",
                    ));
                }
            }
        }
    }
    let mu_of = |g: &Geometry| g.body.map(|b| bodies[b].friction);
    let mut pairs = Vec::new();
    for a in 0..geometries.len() {
        for b in a + 1..geometries.len() {
            let (ga, gb) = (&geometries[a], &geometries[b]);
            if ga.body == gb.body {
                continue;
            }
            // Two geometries that cannot move (world-fixed, or on bodies without joints) never
            // constrain anything.
            let fixed = |g: &Geometry| g.body.is_none_or(|b| chains[b].is_empty());
            if fixed(ga) && fixed(gb) {
                continue;
            }
            let role = |g: &Geometry| g.body.map(|b| bodies[b].role);
            let (ra, rb) = (role(ga), role(gb));
            let names_a = [model_body_name(bodies, ga), ga.name.clone()];
            let names_b = [model_body_name(bodies, gb), gb.name.clone()];
            let listed = |list: &Vec<[String; 2]>| {
                list.iter().any(|[x, y]| {
                    (names_a.contains(x) && names_b.contains(y))
                        || (names_a.contains(y) && names_b.contains(x))
                })
            };
            let has_object = ra == Some(Role::Object) || rb == Some(Role::Object);
            let both_objects = ra == Some(Role::Object) && rb == Some(Role::Object);
            if !listed(&cs.include) {
                // Robot-robot pairs (with the world) when asked for, and the links of one
                // articulated object, but not bodies joined by a joint (they touch at it by
                // design) nor, with `exclude_ancestors`, bodies on one chain.
                let related = related_bodies(bodies, cs, ga.body, gb.body);
                if (both_objects && related) || (!has_object && (!cs.robot_robot || related)) {
                    continue;
                }
            }
            if listed(&cs.exclude) {
                continue;
            }
            // Geometry A is the object side when there is one (forces reported on it).
            let (ia, ib) = if rb == Some(Role::Object) && ra != Some(Role::Object) { (b, a) } else { (a, b) };
            let mu = match (mu_of(&geometries[ia]), mu_of(&geometries[ib])) {
                (Some(x), Some(y)) => harmonic(x, y),
                (Some(x), None) | (None, Some(x)) => x,
                (None, None) => 0.0,
            };
            pairs.push(ContactPair { a: ia, b: ib, mu });
        }
    }
    if pairs.is_empty() {
        return Err(FieldError::missing("contacts", "the task has no contact pairs"));
    }
    Ok((pairs, max_distance))
}

/// For each pair, the velocity coordinates its contact Jacobian can involve (sorted).
pub(super) fn pair_columns(model: &Model) -> Vec<Vec<usize>> {
    model
        .pairs
        .iter()
        .map(|p| {
            let mut c: Vec<usize> = [p.a, p.b]
                .iter()
                .filter_map(|&g| model.geometries[g].body)
                .flat_map(|b| {
                    model.chains[b].iter().flat_map(|&j| {
                        let joint = &model.joints[j];
                        joint.v_index..joint.v_index + joint.kind.nv()
                    })
                })
                .collect();
            c.sort_unstable();
            c.dedup();
            c
        })
        .collect()
}

/// Rejects the contact pairs of shapes without a signed-distance routine (their distance would
/// be silently infinite), all of them in one error: each pair with its two geometries, shapes
/// and bodies (`body(b)` says where body `b` comes from), the supported pairs and what to do.
pub(super) fn check_supported(model: &Model, body: &dyn Fn(usize) -> String) -> Result<(), FieldError> {
    let unsupported: Vec<&ContactPair> = model
        .pairs
        .iter()
        .filter(|p| !pair_supported(&model.geometries[p.a].shape, &model.geometries[p.b].shape))
        .collect();
    if unsupported.is_empty() {
        return Ok(());
    }
    let owner = |g: &Geometry| match g.body {
        Some(b) => body(b),
        None => "the world ([world] shapes)".to_string(),
    };
    let mut lines = String::new();
    let mut exclude = Vec::new();
    for p in &unsupported {
        let (a, b) = (&model.geometries[p.a], &model.geometries[p.b]);
        lines.push_str(&format!(
            "\n  {} ({}) - {} ({}): {} and {}",
            a.name,
            a.shape.type_name(),
            b.name,
            b.shape.type_name(),
            owner(a),
            owner(b)
        ));
        exclude.push(format!("[\"{}\", \"{}\"]", a.name, b.name));
    }
    let n = unsupported.len();
    Err(FieldError::new(
        "contacts",
        crate::text::plural(n, "unsupported shape pair"),
        format!(
            "no signed-distance routine for {}:{lines}\nsupported pairs: {SUPPORTED_PAIRS}.\nfix: leave {} out in [contacts] with exclude = [{}] (geometry or body names), or replace one shape of each pair by spheres",
            if n == 1 { "this shape pair" } else { "these shape pairs" },
            if n == 1 { "it" } else { "them" },
            exclude.join(", ")
        ),
    ))
}

fn model_body_name(bodies: &[Body], g: &Geometry) -> String {
    g.body.map(|b| bodies[b].name.clone()).unwrap_or_else(|| "world".into())
}

fn harmonic(a: f64, b: f64) -> f64 {
    if a + b == 0.0 { 0.0 } else { 2.0 * a * b / (a + b) }
}

/// Whether body `x` is an ancestor of body `y` (`None`: the world).
fn is_ancestor(bodies: &[Body], x: Option<usize>, y: Option<usize>) -> bool {
    let (Some(x), Some(y)) = (x, y) else { return false };
    let mut b = bodies[y].parent;
    while let Some(p) = b {
        if p == x {
            return true;
        }
        b = bodies[p].parent;
    }
    false
}

/// Whether the contact rules leave out the pair of bodies `a` and `b` (`None`: the world) of one
/// kind: joined by a joint (parent and child; the world is the parent of bodies without one) or,
/// with `exclude_ancestors`, on one chain (one finger, the palm and a finger, the links of a rope).
fn related_bodies(bodies: &[Body], cs: &ContactsSpec, a: Option<usize>, b: Option<usize>) -> bool {
    let parent = |x: Option<usize>| x.and_then(|k| bodies[k].parent);
    let adjacent = (a.is_some() && parent(a) == b) || (b.is_some() && parent(b) == a);
    adjacent || (cs.exclude_ancestors && (is_ancestor(bodies, a, b) || is_ancestor(bodies, b, a)))
}
