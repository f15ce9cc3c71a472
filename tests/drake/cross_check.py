#!/usr/bin/env python3
"""Cross-checks contactplan's articulated-object model (`contactplan model --json`) against Drake.

For each case, Drake's MultibodyPlant loads the same SDF file and, at configurations drawn here
(seeded, different from any the Rust tests use), gives the mass matrix (`CalcMassMatrix`), the
generalized gravity force (`CalcGravityGeneralizedForces`) and the spring forces of the joints'
`<dynamics>` (`CalcForceElementsContribution`). contactplan's object block of each must agree to
1e-9 relative (of the largest entry).

Cases:
  rope  tests/data/rope.toml, the rope `rope_planar_10.sdf` (Drake's planar dummy-link chain,
        10 capsule links, springs 0.02 N m/rad); in the plane xy, so gravity (Drake's -z) does not
        act on its coordinates.
  door  tests/drake/door_check.toml, Pang et al.'s `door_rotation.sdf` (hinge from the world, handle
        on the door) with gravity tilted to (2, -3, -9.81) so that it acts on both joints.

Requires pydrake (pip install drake) and numpy, and the contactplan binary ($CONTACTPLAN_BIN or
target/release/contactplan). Exits 1 when a value disagrees, 2 on setup errors.
"""

import json
import os
import subprocess
import sys

import numpy as np
from pydrake.all import MultibodyForces, MultibodyPlant, Parser

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
BIN = os.environ.get("CONTACTPLAN_BIN", os.path.join(ROOT, "target", "release", "contactplan"))
TOL = 1e-9

CASES = {
    "rope": ("tests/data/rope.toml", os.path.join(ROOT, "planners", "models", "rope_planar_10.sdf"), [0.0, 0.0, 0.0]),
    "door": (
        "tests/drake/door_check.toml",
        os.path.join(ROOT, "planners", "models", "door_rotation.sdf"),
        [2.0, -3.0, -9.81],
    ),
}


def contactplan_model(task, q):
    out = subprocess.run(
        [BIN, "model", task, "--q", ",".join(repr(x) for x in q), "--json"],
        cwd=ROOT, capture_output=True, text=True,
    )
    if out.returncode != 0:
        sys.exit(f"contactplan model {task} failed: {out.stderr}")
    return json.loads(out.stdout)


def drake_terms(sdf, gravity, names, q_obj):
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(sdf)
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    idx = [plant.GetJointByName(n).position_start() for n in names]
    if plant.num_positions() != len(names) or plant.num_velocities() != len(names):
        sys.exit(f"{sdf}: Drake has {plant.num_positions()} positions, contactplan {len(names)}")
    q = np.zeros(plant.num_positions())
    q[idx] = q_obj
    plant.SetPositions(ctx, q)
    m = plant.CalcMassMatrix(ctx)[np.ix_(idx, idx)]
    g = plant.CalcGravityGeneralizedForces(ctx)[idx]
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(ctx, forces)
    springs = forces.generalized_forces()[idx]
    return m, g, springs


def compare(what, ours, theirs):
    ours, theirs = np.asarray(ours, float), np.asarray(theirs, float)
    scale = max(np.max(np.abs(theirs)), 1e-300)
    err = np.max(np.abs(ours - theirs)) / scale if theirs.size else 0.0
    ok = err <= TOL or np.max(np.abs(ours - theirs)) <= 1e-15
    print(f"  {what:<14} max relative difference {err:.2e} {'ok' if ok else 'FAIL'}")
    return ok


def main():
    rng = np.random.default_rng(20261222)
    ok = True
    for case, (task, sdf, gravity) in CASES.items():
        start = subprocess.run([BIN, "model", task, "--json"], cwd=ROOT, capture_output=True, text=True)
        if start.returncode != 0:
            sys.exit(f"contactplan model {task} failed: {start.stderr}")
        info = json.loads(start.stdout)
        objects = [c for c in info["coordinates"] if c["role"] == "object"]
        names = [c["name"] for c in objects]
        n_q = len(info["q"])
        for trial in range(5):
            q = list(info["q"])
            for i, c in enumerate(objects):
                lo, hi = c["limits"] if c["limits"] else (-np.pi, np.pi)
                q[i] = float(rng.uniform(max(lo, -2.0), min(hi, 2.0)))
            r = contactplan_model(task, q)
            m, g, springs = drake_terms(sdf, gravity, names, q[: len(names)])
            print(f"{case} q = {np.round(q[:len(names)], 3).tolist()}")
            ok &= compare("mass matrix", r["mass_matrix"], m)
            ok &= compare("gravity", r["gravity_force"], g)
            ok &= compare("springs", r["elastic_force"], springs)
            assert len(q) == n_q
    print("Drake cross-check:", "passed" if ok else "FAILED")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
