//! The planner's validity rules against what second-order dynamics cannot do: no contact pushes
//! across a gap at the next state (`dynamics.gap_rule`), no joint squeezes beyond its effort limit
//! (`dynamics.effort_rule`). Every step of a path planned with a rule obeys it when replayed.

use contactplan::dynamics::{
    ContactReport, GapRule, Simulator, StepOutput, StepRequest, effort_violation, gap_violation,
};
use contactplan::planner::{Edge, PlanProblem, plan};
use contactplan::task::Task;

/// A hand-made step: one contact between the planar hand's ball and a fingertip pushing with
/// `force` along the normal, and the next state `q_next`.
fn step_with_contact(pair: usize, force: f64, q_next: Vec<f64>) -> StepOutput {
    let normal = [0.0, 1.0, 0.0];
    StepOutput {
        q_next,
        contacts: vec![ContactReport {
            pair,
            phi: 0.0,
            normal,
            force: normal.map(|n| n * force),
            p_a: [0.0; 3],
            p_b: [0.0; 3],
        }],
        ..Default::default()
    }
}

fn hand_text() -> String {
    contactplan::task::PLANAR_HAND.to_string()
}

/// The signed distance of pair `pair` at `q`.
fn pair_phi(task: &Task, q: &[f64], pair: usize) -> f64 {
    let mut c = contactplan::dynamics::Constraints::<f64>::default();
    c.build(&task.model, contactplan::dynamics::FrictionCone::Pyramid, 2, 1.0, q);
    c.contacts.iter().find(|c| c.pair == pair).unwrap().phi
}

#[test]
fn the_gap_rule_flags_a_push_across_an_open_gap_only() {
    let task = Task::builtin("planar_hand").unwrap();
    let m = &task.model;
    let q = task.query.start.clone();
    let pair = (0..m.pairs.len()).find(|&p| m.geometries[m.pairs[p].a].name == "ball").unwrap();
    let phi = pair_phi(&task, &q, pair);
    let rule = GapRule { gap: phi - 1e-6, force: 1.0 };
    let mut frames = Default::default();
    // Pushing with 5 N across a gap just over the rule's: flagged, with the gap and the force.
    let v = gap_violation(m, &step_with_contact(pair, 5.0, q.clone()), &rule, &mut frames).unwrap();
    assert_eq!(v.pair, pair);
    assert!((v.gap - phi).abs() < 1e-12 && (v.force - 5.0).abs() < 1e-12, "{v:?}");
    // The same gap with a force under the threshold, or a wider tolerance: not flagged.
    assert!(gap_violation(m, &step_with_contact(pair, 0.5, q.clone()), &rule, &mut frames).is_none());
    let wide = GapRule { gap: phi + 1e-6, ..rule };
    assert!(gap_violation(m, &step_with_contact(pair, 5.0, q), &wide, &mut frames).is_none());
}

#[test]
fn the_effort_rule_compares_the_settled_squeeze_with_the_limit() {
    let text = hand_text().replacen("kp = 50.0 }", "kp = 50.0, effort = 2.0 }", 1);
    let task = Task::parse(&text, "effort").unwrap();
    let m = &task.model;
    assert_eq!(m.robot_joints()[0].effort, Some(2.0));
    let q = task.query.start.clone();
    let mut u = q[m.n_u_obj..].to_vec();
    u[0] += 0.039; // 50 * 0.039 = 1.95 N m: within 2
    assert_eq!(effort_violation(m, &u, &q), None);
    u[0] += 0.002; // 2.05 N m
    let (joint, tau) = effort_violation(m, &u, &q).unwrap();
    assert_eq!(joint, 0);
    assert!((tau - 50.0 * 0.041).abs() < 1e-9, "{tau}");
    // The other joints have no limit: any squeeze passes.
    let mut u2 = q[m.n_u_obj..].to_vec();
    u2[1] += 1.0;
    assert_eq!(effort_violation(m, &u2, &q), None);
}

/// Plans the planar hand with both rules (a limit on every joint) and replays the path: no step
/// pushes across a gap and none squeezes beyond a limit, and the planner counted the extensions
/// it refused.
#[test]
fn a_path_planned_with_the_rules_obeys_them() {
    let mut text = hand_text();
    for kp in ["kp = 50.0 }", "kp = 25.0 }"] {
        text = text.replace(kp, &kp.replace(" }", ", effort = 4.0 }"));
    }
    let text = text.replacen(
        "kappa = 100.0\n",
        "kappa = 100.0\neffort_rule = true\n\n[dynamics.gap_rule]\ngap = 0.002\nforce = 1.0\n",
        1,
    );
    let mut task = Task::parse(&text, "rules").unwrap();
    task.planner.max_nodes = 400;
    let g = task.goal_cost(&task.query.goal);
    let p: PlanProblem = task.plan_problem(&g);
    let r = plan(&p, 1, None, &mut ()).unwrap();
    assert!(r.failures.gap > 0 && r.failures.effort > 0, "{:?}", r.failures);
    let m = &task.model;
    let rule = task.dynamics.gap_rule.unwrap();
    let mut sim = Simulator::new(m, task.dynamics.clone());
    let mut frames = Default::default();
    let req = StepRequest { contacts: true, ..StepRequest::exact() };
    let mut checked = 0;
    for node in &r.nodes {
        let (Some(parent), Edge::Command(u)) = (node.parent, &node.edge) else { continue };
        let out = sim.step(&r.nodes[parent].q, u, &req).unwrap();
        assert_eq!(out.q_next, node.q);
        assert!(gap_violation(m, &out, &rule, &mut frames).is_none());
        assert!(effort_violation(m, u, &out.q_next).is_none());
        checked += 1;
    }
    assert!(checked > 50, "{checked} command nodes");
}
