//! The reported path: the tree's root-to-best node sequence with consecutive regrasps at the same
//! object pose collapsed into one (the robot only moves off-contact between them, so only the
//! last robot configuration matters to whoever executes the path). A regrasp followed by one with
//! a transition motion ([`Node::motion`], which starts from the state before the run) is always
//! collapsed. The tree keeps every node.

use super::node::{Edge, Node};

/// `path` (node indices from the root, as in [`super::PlanResult::path`]) with every regrasp
/// node dropped whose successor on the path is also a regrasp at the same object pose: a run of
/// consecutive regrasps becomes its last one; one whose successor has a transition motion is
/// dropped whatever its pose (the motion starts from the state before the run). Other nodes are
/// kept in order.
pub fn collapse_regrasps(nodes: &[Node], path: &[usize], n_obj: usize) -> Vec<usize> {
    let is_regrasp = |i: usize| matches!(nodes[i].edge, Edge::Regrasp);
    path.iter()
        .enumerate()
        .filter(|&(k, &i)| {
            let next = path.get(k + 1).copied();
            !(is_regrasp(i)
                && next.is_some_and(|j| {
                    is_regrasp(j)
                        && (!nodes[j].motion.is_empty() || nodes[j].q[..n_obj] == nodes[i].q[..n_obj])
                }))
        })
        .map(|(_, &i)| i)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DenseMat;
    use crate::planner::Reachability;

    fn node(q: &[f64], parent: Option<usize>, edge: Edge) -> Node {
        let b = DenseMat::zeros(3, 2);
        Node {
            q: q.to_vec(),
            parent,
            edge,
            c: q.to_vec(),
            reach: Reachability::new(&q[..3], &b, 1e-2),
            b_tan: b.clone(),
            b,
            iteration: 0,
            motion: Vec::new(),
        }
    }

    #[test]
    fn consecutive_regrasps_at_one_pose_become_the_last() {
        let nodes = vec![
            node(&[0.0, 0.0, 0.0, -0.6, 0.0], None, Edge::Root),
            node(&[0.0, 0.0, 0.0, -1.0, 0.5], Some(0), Edge::Regrasp),
            node(&[0.0, 0.0, 0.0, -1.2, 0.1], Some(1), Edge::Regrasp),
            node(&[0.0, 0.0, 0.0, 0.0, 0.6], Some(2), Edge::Regrasp),
            node(&[0.0, -0.1, 0.0, 0.0, 0.55], Some(3), Edge::Command(vec![0.0, 0.5])),
            node(&[0.0, -0.1, 0.0, 0.3, 0.6], Some(4), Edge::Regrasp),
            node(&[0.0, -0.2, 0.0, 0.3, 0.55], Some(5), Edge::Command(vec![0.3, 0.5])),
            node(&[0.0, -0.2, 0.0, 0.2, 0.6], Some(6), Edge::Regrasp),
        ];
        let path: Vec<usize> = (0..nodes.len()).collect();
        // 1 and 2 give way to 3; the single regrasps 5 and 7 stay.
        assert_eq!(collapse_regrasps(&nodes, &path, 3), vec![0, 3, 4, 5, 6, 7]);
        // Regrasps at different object poses are not merged (never produced by the planner, but
        // the rule is about the pose).
        let mut moved = nodes.clone();
        moved[1].q[0] = 0.5;
        assert_eq!(collapse_regrasps(&moved, &path, 3), vec![0, 1, 3, 4, 5, 6, 7]);
        assert_eq!(collapse_regrasps(&nodes, &[], 3), Vec::<usize>::new());
        assert_eq!(collapse_regrasps(&nodes, &[0, 1], 3), vec![0, 1]);
        // A regrasp followed by one with a transition motion goes, whatever its pose (the motion
        // starts before the run).
        let mut moving = moved.clone();
        moving[2].motion = vec![(moving[2].q.clone(), vec![-1.2, 0.1])];
        assert_eq!(collapse_regrasps(&moving, &path, 3), vec![0, 3, 4, 5, 6, 7]);
    }
}
