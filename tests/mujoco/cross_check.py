#!/usr/bin/env python3
"""Cross-checks contactplan's second-order simulator (`contactplan execute`) against MuJoCo.

The task TOML is translated into an MJCF model programmatically (see `build_mjcf`), the
trajectory is executed in MuJoCo with the same first-order-hold reference, the same joint PD
controllers and the same per-segment resets as `contactplan execute --reset segments`, and the
state at the end of every trajectory step is compared with contactplan's `--states` output.

Scenarios (`--scenario`):
  planar_hand   the planar_hand trajectories given with --traj (default planar_hand_seed{1,2,3}.json
                here, `contactplan plan --task planar_hand --seed N --trajectory`):
                ball end pose per segment, and a no-contact run (the same commands, the ball moved
                far away) that isolates the PD / inertia model: joint trajectories must agree.
  ball_push_3d  tests/mujoco/ball_push_3d.toml with tests/mujoco/ball_push_3d.json: a free ball
                under gravity on a ground box, pushed by a sphere on 3 prismatic joints.
  all           both (default).

Requires mujoco and numpy (pip install mujoco numpy) and the contactplan binary
($CONTACTPLAN_BIN or --bin). Exits 1 when an agreement threshold is exceeded, 2 on setup errors.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

try:
    import tomllib  # Python 3.11+
except ImportError:  # pragma: no cover
    try:
        import tomli as tomllib  # type: ignore
    except ImportError:
        sys.exit("needs Python 3.11+ (tomllib) or the tomli package")

import numpy as np
import mujoco

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

# contactplan's [dynamics.second_order] defaults (src/dynamics/second_order/settings.rs).
JOINT_INERTIA = 1e-4  # revolute robot joints, kg m^2
JOINT_MASS = 0.1  # prismatic robot joints, kg
LINK_MASS = 1e-9  # MuJoCo needs a positive mass on moving bodies; negligible next to the armature


# --------------------------------------------------------------------------------------------
# Task TOML -> MJCF
# --------------------------------------------------------------------------------------------


def die(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


def rot_rpy(rpy):
    """R = Rz(yaw) Ry(pitch) Rx(roll) (fixed-axis roll, pitch, yaw, the URDF convention)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def mat_to_quat(m):
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(m, dtype=float).reshape(9))
    return q


def fmt(v):
    return " ".join(repr(float(x)) for x in v)


class Frame:
    """Maps task coordinates to 3D: planar tasks live in `plane` (e1, e2; normal e1 x e2)."""

    def __init__(self, task):
        plane = task.get("task", {}).get("plane")
        self.planar = plane is not None and plane != "3d"
        if self.planar:
            ax = {"x": np.eye(3)[0], "y": np.eye(3)[1], "z": np.eye(3)[2]}
            self.e1, self.e2 = ax[plane[0]], ax[plane[1]]
            self.normal = np.cross(self.e1, self.e2)

    def point(self, p):
        if p is None:
            return np.zeros(3)
        if self.planar:
            return p[0] * self.e1 + p[1] * self.e2
        return np.array(p, dtype=float)

    def vec(self, v):
        return self.point(v)

    def rot(self, spec):
        """Rotation of a frame given `angle` (planar) or `rpy` (3D), as a quaternion or None."""
        if self.planar and spec.get("angle") is not None:
            a = spec["angle"]
            q = np.zeros(4)
            mujoco.mju_axisAngle2Quat(q, self.normal, a)
            return q
        if spec.get("rpy") is not None:
            return mat_to_quat(rot_rpy(spec["rpy"]))
        return None

    def gravity(self, g):
        return self.vec(g) if g is not None else np.zeros(3)


def harmonic(a, b):
    return 0.0 if a + b == 0 else 2 * a * b / (a + b)


def build_mjcf(task, opt):
    """Returns (MJCF string, layout) for a task dict; layout maps contactplan's q to MuJoCo's."""
    fr = Frame(task)
    so = task.get("dynamics", {}).get("second_order", {})
    joint_inertia = so.get("joint_inertia", JOINT_INERTIA)
    joint_mass = so.get("joint_mass", JOINT_MASS)
    zeta = so.get("damping_ratio", 1.0)
    if so.get("damping") is not None or so.get("velocity_feedforward", True) is not True:
        die("dynamics.second_order.damping / velocity_feedforward = false are not supported here")
    bodies = task["bodies"]
    names = [b["name"] for b in bodies]
    by_name = {b["name"]: b for b in bodies}
    children = {n: [] for n in names}
    children["world"] = []
    for b in bodies:
        children[b.get("parent", "world")].append(b["name"])

    # Which bodies move (a joint in their chain) and their parents.
    def chain_has_joint(n):
        while n != "world":
            b = by_name[n]
            if b.get("joints") or b.get("joint"):
                return True
            n = b.get("parent", "world")
        return False

    moving = {n: chain_has_joint(n) for n in names}

    geoms = []  # (geom name, body name or 'world', friction)
    coord_map = []  # per contactplan coordinate: ('joint', mj joint name) or ('free', jname, part)
    actuators = []  # (joint name, kp, m_j)
    xml_body = []

    def shape_xml(gname, s):
        kind = s["type"]
        pos = fr.point(s.get("origin", s.get("position")))
        q = fr.rot(s)
        attrs = f'name="{gname}" pos="{fmt(pos)}" contype="0" conaffinity="0" group="1"'
        if q is not None:
            attrs += f' quat="{fmt(q)}"'
        if kind == "sphere":
            return f'<geom type="sphere" size="{s["radius"]}" {attrs} mass="0"/>'
        if kind == "box":
            size = s["size"]
            if fr.planar:
                # A planar rectangle: a box with a large extent along the normal.
                half = 0.5 * (np.abs(size[0] * fr.e1) + np.abs(size[1] * fr.e2)) + 10.0 * np.abs(fr.normal)
            else:
                half = 0.5 * np.array(size, dtype=float)
            return f'<geom type="box" size="{fmt(half)}" {attrs} mass="0"/>'
        if kind == "capsule":
            # contactplan: the core segment along the shape frame's first axis; MuJoCo: along z.
            seg_dir = fr.e1 if fr.planar else np.array([1.0, 0, 0])
            rq = q if q is not None else np.array([1.0, 0, 0, 0])
            d = np.zeros(3)
            mujoco.mju_rotVecQuat(d, seg_dir, rq)
            half = 0.5 * s["length"] * d
            return (
                f'<geom type="capsule" size="{s["radius"]}" fromto="{fmt(pos - half)} {fmt(pos + half)}" '
                f'name="{gname}" contype="0" conaffinity="0" mass="0"/>'
            )
        raise ValueError(f"shape type {kind} not supported")

    def slide_body_mass(b):
        js = b.get("joints", [])
        if b["role"] != "robot" or not js or children[b["name"]] or b.get("parent", "world") != "world":
            return None
        if any(j["type"] != "prismatic" for j in js):
            return None
        ax = [fr.vec(j["axis"]) / np.linalg.norm(fr.vec(j["axis"])) for j in js]
        if any(abs(float(np.dot(ax[i], ax[k]))) > 1e-12 for i in range(len(ax)) for k in range(i + 1, len(ax))):
            return None
        return joint_mass

    def emit(n, indent):
        b = by_name[n]
        pad = "  " * indent
        pos = fr.point(b.get("origin"))
        q = fr.rot(b)
        attrs = f'name="{n}" pos="{fmt(pos)}"'
        if q is not None:
            attrs += f' quat="{fmt(q)}"'
        robot = b["role"] == "robot"
        if robot and moving[n]:
            attrs += ' gravcomp="1"'  # contactplan's robots are gravity-compensated
        out = [f"{pad}<body {attrs}>"]
        if b["role"] == "object":
            inertia = b["inertia"]
            if fr.planar:
                diag = [inertia] * 3
                out.append(f'{pad}  <inertial pos="0 0 0" mass="{b["mass"]}" diaginertia="{fmt(diag)}"/>')
            elif isinstance(inertia[0], list):
                I = np.array(inertia, dtype=float)
                full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
                out.append(f'{pad}  <inertial pos="0 0 0" mass="{b["mass"]}" fullinertia="{fmt(full)}"/>')
            else:
                out.append(f'{pad}  <inertial pos="0 0 0" mass="{b["mass"]}" diaginertia="{fmt(inertia)}"/>')
        elif moving[n]:
            out.append(f'{pad}  <inertial pos="0 0 0" mass="{slide_body_mass(b) or LINK_MASS}" diaginertia="1e-12 1e-12 1e-12"/>')
        # Joints.
        if b.get("joint") == "planar":
            pnames = task["task"]["plane"]
            for c, a in ((pnames[0], fr.e1), (pnames[1], fr.e2)):
                jn = f"{n}_{c}"
                out.append(f'{pad}  <joint name="{jn}" type="slide" axis="{fmt(a)}" limited="false"/>')
                coord_map.append(("joint", jn))
            jn = f"{n}_theta"
            out.append(f'{pad}  <joint name="{jn}" type="hinge" axis="{fmt(fr.normal)}" limited="false"/>')
            coord_map.append(("joint", jn))
        elif b.get("joint") == "free":
            jn = f"{n}_free"
            out.append(f'{pad}  <freejoint name="{jn}"/>')
            coord_map.append(("free", jn))
        for j in b.get("joints", []):
            typ = j["type"]
            if typ == "revolute":
                axis = fr.normal if fr.planar else np.array(j["axis"], dtype=float)
                mj, mtype = joint_inertia, "hinge"
            elif typ == "prismatic":
                axis = fr.vec(j["axis"])
                mj, mtype = joint_mass, "slide"
            else:
                raise ValueError(f"joint type {typ}")
            axis = axis / np.linalg.norm(axis)
            # A body on orthogonal slides only: its mass is the joint mass (M = m I exactly), no
            # armature. MuJoCo's contact softness scales with body_invweight0, which for such
            # "simple" bodies comes from the body mass alone (1e9 for LINK_MASS: no contact).
            arm = 0.0 if (not robot or slide_body_mass(b)) else mj
            out.append(
                f'{pad}  <joint name="{j["name"]}" type="{mtype}" axis="{fmt(axis)}" armature="{arm}" '
                f'damping="0" limited="false"/>'
            )
            coord_map.append(("joint", j["name"]))
            if robot:
                actuators.append((j["name"], j["kp"], mj))
        for i, s in enumerate(b.get("shapes", [])):
            gname = s.get("name", n if len(b["shapes"]) == 1 else f"{n}_{i}")
            geoms.append((gname, n, b.get("friction")))
            out.append(pad + "  " + shape_xml(gname, s))
        for c in children[n]:
            out.extend(emit(c, indent + 1))
        out.append(f"{pad}</body>")
        return out

    world_geoms = []
    for i, s in enumerate(task.get("world", {}).get("shapes", [])):
        gname = s.get("name", f"world_{i}")
        geoms.append((gname, "world", task.get("world", {}).get("friction")))
        world_geoms.append("    " + shape_xml(gname, s))
    for n in children["world"]:
        xml_body.extend(emit(n, 2))

    # Contact pairs (src/model/pairs.rs): every object geometry with every geometry of another
    # body or the world; robot-robot and robot-world pairs unless the bodies are the same, both
    # static, or parent and child (the world is the parent of parentless bodies).
    cs = task.get("contacts", {})
    robot_robot = cs.get("robot_robot", True)
    exclude = {frozenset(p) for p in cs.get("exclude", [])}
    role = {n: by_name[n]["role"] for n in names}
    role["world"] = "world"
    parent = {n: by_name[n].get("parent", "world") for n in names}
    pairs = []
    for i in range(len(geoms)):
        for k in range(i + 1, len(geoms)):
            ga, ba, fa = geoms[i]
            gb, bb, fb = geoms[k]
            if ba == bb:
                continue
            sa = ba == "world" or not moving[ba]
            sb = bb == "world" or not moving[bb]
            if sa and sb:
                continue
            if role[ba] != "object" and role[bb] != "object":
                if not robot_robot:
                    continue
                if (ba != "world" and parent[ba] == bb) or (bb != "world" and parent[bb] == ba):
                    continue
            if frozenset((ga, gb)) in exclude or frozenset((ba, bb)) in exclude:
                continue
            if fa is not None and fb is not None:
                mu = harmonic(fa, fb)
            else:
                mu = fa if fa is not None else (fb if fb is not None else 0.0)
            pairs.append((ga, gb, mu))

    dt = opt.dt
    solref = f"{opt.timeconst} 1" if opt.timeconst > 0 else opt.solref
    pair_xml = "\n".join(
        f'    <pair geom1="{a}" geom2="{b}" condim="3" friction="{max(mu, 1e-9)} {max(mu, 1e-9)} 0.005 0.0001 0.0001" '
        f'solref="{solref}" solimp="{opt.solimp}" margin="0"/>'
        for a, b, mu in pairs
    )
    kd_of = {}
    act_xml = []
    for jn, kp, mj in actuators:
        kd = 2.0 * zeta * math.sqrt(kp * mj)
        kd_of[jn] = kd
        # 'native': kv = Kd, MuJoCo's implicitfast treats the damping implicitly, the stiffness
        # explicitly. 'matched': contactplan's step is also implicit in the stiffness,
        # tau = Kp (r - q - dt v) + Kd (r' - v): a velocity gain Kd + dt Kp with ctrl
        # Kd r' / (Kd + dt Kp) gives exactly that discretization.
        kv = kd + dt * kp if opt.pd == "matched" else kd
        act_xml.append(f'    <position name="p_{jn}" joint="{jn}" kp="{kp}" ctrllimited="false"/>')
        act_xml.append(f'    <velocity name="v_{jn}" joint="{jn}" kv="{kv}" ctrllimited="false"/>')
    g = fr.gravity(task.get("task", {}).get("gravity"))
    xml = f"""<mujoco model="{task.get('task', {}).get('name', 'task')}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{dt}" integrator="{opt.integrator}" gravity="{fmt(g)}" cone="{opt.cone}"
          solver="Newton" iterations="200" tolerance="1e-12" ls_iterations="50"
          noslip_iterations="{opt.noslip}"/>
  <worldbody>
{chr(10).join(world_geoms)}
{chr(10).join(xml_body)}
  </worldbody>
  <contact>
{pair_xml}
  </contact>
  <actuator>
{chr(10).join(act_xml)}
  </actuator>
</mujoco>
"""
    return xml, dict(coord_map=coord_map, actuators=actuators, kd=kd_of, pairs=pairs)


# --------------------------------------------------------------------------------------------
# Execution in MuJoCo (mirrors src/execute/mod.rs)
# --------------------------------------------------------------------------------------------


class MjPlant:
    def __init__(self, task, opt):
        self.xml, self.layout = build_mjcf(task, opt)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.opt = opt
        m = self.model
        # contactplan q order: objects first, then robots, each body's joints in order. The MJCF
        # is emitted in body tree order; build the map from contactplan coordinates.
        self.entries = []  # (kind, qposadr, dofadr)
        objs, robs = [], []
        for kind, jn in self.layout["coord_map"]:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jn)
            body = m.jnt_bodyid[jid]
            is_robot = m.body_gravcomp[body] > 0 or jn in dict((a[0], 1) for a in self.layout["actuators"])
            (robs if is_robot else objs).append((kind, m.jnt_qposadr[jid], m.jnt_dofadr[jid]))
        self.entries = objs + robs
        self.n_robot = len(robs)
        self.act_p = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"p_{a[0]}") for a in self.layout["actuators"]]
        self.act_v = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"v_{a[0]}") for a in self.layout["actuators"]]
        # Robot actuators in contactplan's u order (robot bodies in file order = emission order
        # for the tasks here; checked against the trajectory's command names by the caller).
        self.robot_joint_names = [a[0] for a in self.layout["actuators"]]

    def set_q(self, q):
        d = self.data
        i = 0
        for kind, qa, _ in self.entries:
            if kind == "free":
                # contactplan: qw qx qy qz x y z; MuJoCo: x y z qw qx qy qz.
                d.qpos[qa + 3 : qa + 7] = q[i : i + 4]
                d.qpos[qa : qa + 3] = q[i + 4 : i + 7]
                i += 7
            else:
                d.qpos[qa] = q[i]
                i += 1
        assert i == len(q), (i, len(q))

    def get_q(self):
        d = self.data
        out = []
        for kind, qa, _ in self.entries:
            if kind == "free":
                quat = np.array(d.qpos[qa + 3 : qa + 7])
                out.extend(list(quat / np.linalg.norm(quat)) + list(d.qpos[qa : qa + 3]))
            else:
                out.append(float(d.qpos[qa]))
        return np.array(out)

    def set_robot_q(self, qr):
        d = self.data
        for x, (kind, qa, da) in zip(qr, self.entries[len(self.entries) - self.n_robot :]):
            d.qpos[qa] = x
            d.qvel[da] = 0.0

    def zero_vel(self):
        self.data.qvel[:] = 0.0
        self.data.act[:] = 0.0
        self.data.qacc_warmstart[:] = 0.0

    def track(self, r0, u, h):
        """One trajectory step: the first-order hold from r0 to u over h."""
        m, d, opt = self.model, self.data, self.opt
        n = int(round(h / opt.dt))
        r0, u = np.asarray(r0), np.asarray(u)
        rdot = (u - r0) / h
        kps = np.array([a[1] for a in self.layout["actuators"]])
        kds = np.array([self.layout["kd"][a[0]] for a in self.layout["actuators"]])
        if opt.pd == "matched":
            vctrl = kds * rdot / (kds + opt.dt * kps)
        else:
            vctrl = rdot
        pen = 0.0
        for i in range(1, n + 1):
            s = i / n
            d.ctrl[self.act_p] = r0 + s * (u - r0)  # the reference at the substep's end, as contactplan
            d.ctrl[self.act_v] = vctrl
            mujoco.mj_step(m, d)
            if d.ncon:
                pen = max(pen, max(-d.contact[c].dist for c in range(d.ncon)))
        return pen


def run_mujoco(plant, traj):
    """Executes `traj` with per-segment resets; returns the state at every step's end."""
    steps = traj["steps"]
    nr = plant.n_robot
    q = np.array(steps[0]["q"], dtype=float)
    plant.set_q(q)
    plant.zero_vel()
    mujoco.mj_forward(plant.model, plant.data)
    r = q[len(q) - nr :].copy()
    states = [plant.get_q()]
    seg = steps[0]["segment"]
    pen = 0.0
    for k in range(1, len(steps)):
        st = steps[k]
        if st["segment"] != seg:
            seg = st["segment"]
            plant.set_q(np.array(st["q"], dtype=float))
            plant.zero_vel()
            r = np.array(st["q"][len(st["q"]) - nr :], dtype=float)
        if st.get("u") is None:
            # Teleport: robot at the step's configuration at rest, the object where it is.
            qr = np.array(st["q"][len(st["q"]) - nr :], dtype=float)
            plant.set_robot_q(qr)
            r = qr
        else:
            pen = max(pen, plant.track(r, st["u"], traj["h"]))
            r = np.array(st["u"], dtype=float)
        mujoco.mj_forward(plant.model, plant.data)
        states.append(plant.get_q())
    return np.array(states), pen


def run_contactplan(binary, traj_path, task_path, dt, extra=()):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "states.json")
        cmd = [binary, "execute", traj_path, "--reset", "segments", "--dt", str(dt), "--states", out, "--json"]
        if task_path:
            cmd += ["--task", task_path]
        cmd += list(extra)
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode not in (0, 3):
            sys.stderr.write(p.stderr)
            die(f"contactplan failed ({p.returncode}): {' '.join(cmd)}")
        with open(out) as f:
            states = json.load(f)
        report = json.loads(p.stdout)
    return np.array([s["q"] for s in states["steps"]], dtype=float), report


# --------------------------------------------------------------------------------------------
# Comparison
# --------------------------------------------------------------------------------------------


def quat_angle(a, b):
    d = abs(float(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return 2.0 * math.acos(min(1.0, d))


def object_diff(qa, qb, obj_layout):
    """(position difference m, angle difference rad) of the object coordinates."""
    pos, ang = 0.0, 0.0
    i = 0
    for kind in obj_layout:
        if kind == "free":
            ang = max(ang, quat_angle(qa[i : i + 4], qb[i : i + 4]))
            pos = max(pos, float(np.linalg.norm(qa[i + 4 : i + 7] - qb[i + 4 : i + 7])))
            i += 7
        elif kind == "slide":
            pos = math.hypot(pos, qa[i] - qb[i])
            i += 1
        else:
            ang = math.hypot(ang, qa[i] - qb[i])
            i += 1
    return pos, ang


def segments_of(traj):
    """[(segment, first step, last step)] of the steps with commands."""
    out = []
    for k, s in enumerate(traj["steps"]):
        if k == 0:
            continue
        if not out or out[-1][0] != s["segment"]:
            out.append([s["segment"], k, k])
        else:
            out[-1][2] = k
    return out


def obj_kinds(plant):
    kinds = []
    m = plant.model
    for kind, qa, da in plant.entries[: len(plant.entries) - plant.n_robot]:
        if kind == "free":
            kinds.append("free")
        else:
            jid = [j for j in range(m.njnt) if m.jnt_qposadr[j] == qa][0]
            kinds.append("slide" if m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE else "hinge")
    return kinds


def summarize(name, vals):
    v = np.array(vals)
    return f"{name}: median {np.median(v):.3g}, max {np.max(v):.3g}"


def compare_traj(args, label, traj, traj_path, task, task_path, thresholds, failures, cp_task=None, cp_args=()):
    """Runs both engines on one trajectory (args: the MuJoCo options incl. dt, timeconst, pd;
    cp_task: a different task file for contactplan, for mutation tests)."""
    plant = MjPlant(task, args)
    print(f"\n== {label}: MuJoCo dt {args.dt}, solref {solref_of(args)}, PD {args.pd}")
    if args.dump_xml:
        with open(args.dump_xml, "w") as f:
            f.write(plant.xml)
    robot_names = plant.robot_joint_names
    if robot_names != traj["commands"]:
        die(f"command order differs: MJCF {robot_names}, trajectory {traj['commands']}")
    cp, report = run_contactplan(args.bin, traj_path, cp_task or task_path, args.dt, cp_args)
    mj, mj_pen = run_mujoco(plant, traj)
    if cp.shape != mj.shape:
        die(f"{label}: state shapes differ {cp.shape} vs {mj.shape}")
    bad = int(plant.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
    if bad:
        failures.append(f"{label}: MuJoCo reported {bad} unstable steps (bad qacc)")
    kinds = obj_kinds(plant)
    n_obj = len(cp[0]) - plant.n_robot
    joint_err = np.abs(cp[:, n_obj:] - mj[:, n_obj:]).max()
    print(f"   {len(traj['steps'])} steps, {len(plant.layout['pairs'])} contact pairs")
    print(
        f"   contactplan: penetration {report.get('penetration', float('nan')):.2e} m, "
        f"peak torque {report.get('peak_torque', float('nan')):.3g}; MuJoCo: deepest contact {mj_pen:.2e} m"
    )
    print(f"   {'seg':>3} {'steps':>9} {'d_pos(m)':>10} {'d_ang(rad)':>10} {'cp moved':>9} {'mj moved':>9} {'d_joint':>9}")
    dps, das, moves, rel_fail = [], [], [], []
    for seg, a, b in segments_of(traj):
        dp, da = object_diff(cp[b], mj[b], kinds)
        start = np.array(traj["steps"][a - 1 if a == 1 else a]["q"], dtype=float)
        mv_cp = sum(object_diff(cp[b], start, kinds))
        mv_mj = sum(object_diff(mj[b], start, kinds))
        dj = np.abs(cp[a : b + 1, n_obj:] - mj[a : b + 1, n_obj:]).max()
        print(f"   {seg:>3} {a:>4}-{b:<4} {dp:>10.4f} {da:>10.4f} {mv_cp:>9.3f} {mv_mj:>9.3f} {dj:>9.2e}")
        if "rel" in thresholds:
            a_, b_ = thresholds["rel"]
            if dp + da > a_ * max(mv_cp, mv_mj) + b_:
                rel_fail.append(seg)
        dps.append(dp)
        das.append(da)
        moves.append(max(mv_cp, mv_mj))
    print("   " + summarize("ball position difference (m)", dps))
    print("   " + summarize("ball angle difference (rad)", das))
    print(f"   robot joints: max |q_cp - q_mj| = {joint_err:.3e}")
    if args.verbose:
        for k in range(len(cp)):
            print(f"     step {k:>3}: cp {np.round(cp[k], 4).tolist()}\n               mj {np.round(mj[k], 4).tolist()}")
    res = dict(pos=dps, ang=das, joint=joint_err, cp=cp, mj=mj)
    if "rel" in thresholds:
        a_, b_ = thresholds["rel"]
        ok = not rel_fail
        print(f"   check per segment d_pos + d_ang <= {a_} * moved + {b_}: {'ok' if ok else 'FAIL in segments ' + str(rel_fail)}")
        if not ok:
            failures.append(f"{label}: segments {rel_fail} differ by more than {a_} * motion + {b_}")
    for key, lim in thresholds.items():
        if key == "rel":
            continue
        val = {"pos_median": np.median(dps), "pos_max": np.max(dps), "ang_median": np.median(das),
               "ang_max": np.max(das), "joint": joint_err}[key]
        ok = val <= lim
        print(f"   check {key:<10} {val:.3e} <= {lim:.1e}: {'ok' if ok else 'FAIL'}")
        if not ok:
            failures.append(f"{label}: {key} = {val:.3e} > {lim:.1e}")
    return res


SLOW_ROBOT = {"joint_inertia": 0.05, "damping_ratio": 0.3}


def slow_task_file(task_path, cp_task=None):
    """contactplan's copy of the task with SLOW_ROBOT as its [dynamics.second_order]."""
    with open(cp_task or task_path) as f:
        text = f.read()
    if "[dynamics.second_order]" in text:
        die(f"{task_path} has a [dynamics.second_order] section already")
    text += "\n[dynamics.second_order]\n" + "".join(f"{k} = {v}\n" for k, v in SLOW_ROBOT.items())
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(text)
        return f.name


def no_contact_variant(traj, far):
    """The same commands and resets with the object moved far away (no contact anywhere)."""
    t = json.loads(json.dumps(traj))
    for s in t["steps"]:
        s["q"][1] = s["q"][1] + far  # planar_hand: ball_z
    return t


def solref_of(opt):
    return f"{opt.timeconst} 1" if opt.timeconst > 0 else opt.solref


def with_dt(args, dt, pd=None):
    """MuJoCo options at time step dt: contact time constant timeconst_factor * dt (MuJoCo
    recommends at least 2 dt), unless --solref is used."""
    o = argparse.Namespace(**vars(args))
    o.dt = dt
    o.timeconst = args.timeconst_factor * dt if args.timeconst_factor > 0 else 0.0
    if pd:
        o.pd = pd
    return o


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.environ.get("CONTACTPLAN_BIN", "contactplan"))
    ap.add_argument("--scenario", choices=["planar_hand", "ball_push_3d", "all"], default="all")
    ap.add_argument("--traj", nargs="*", default=None, help="planar_hand trajectories (JSON)")
    ap.add_argument("--dt-free", type=float, default=1e-3, help="time step of the no-contact runs (contactplan's default)")
    ap.add_argument("--dt-hand", type=float, default=1e-4,
                    help="time step of the planar_hand contact runs (MuJoCo's contact is too soft for the "
                         "light fingers at 1e-3, see README)")
    ap.add_argument("--dt-push", type=float, default=1e-3, help="time step of the ball_push_3d run")
    ap.add_argument("--pd", choices=["matched", "native"], default="matched",
                    help="PD discretization in MuJoCo for the contact runs (see build_mjcf); default matched")
    ap.add_argument("--integrator", default="implicitfast")
    ap.add_argument("--cone", default="elliptic", choices=["elliptic", "pyramidal"])
    ap.add_argument("--timeconst-factor", type=float, default=2.0,
                    help="contact solref time constant in units of dt (default 2: MuJoCo's stiffest "
                         "recommended); 0: use --solref")
    ap.add_argument("--solref", default="-1e6 -100")
    ap.add_argument("--solimp", default="0.99 0.999 0.0001 0.5 2")
    ap.add_argument("--noslip", type=int, default=0)
    ap.add_argument("--dump-xml", default=None)
    ap.add_argument("--push-task", default=None, help="ball_push_3d task file (default tests/mujoco/ball_push_3d.toml)")
    ap.add_argument("--cp-task", default=None,
                    help="a different task file for contactplan only (mutation test: the check should fail)")
    ap.add_argument("--cp-args", default="", help="extra arguments for contactplan execute (e.g. '--damping-ratio 0.5')")
    ap.add_argument("--verbose", action="store_true", help="print every step's state")
    args = ap.parse_args()
    cp_args = args.cp_args.split()
    print(f"MuJoCo {mujoco.__version__}; integrator {args.integrator}, cone {args.cone}, solimp {args.solimp}, "
          f"noslip {args.noslip}; contactplan {args.bin}")
    failures = []
    if args.scenario in ("planar_hand", "all"):
        task_path = os.path.join(REPO, "planners", "planar_hand.toml")
        with open(task_path, "rb") as f:
            task = tomllib.load(f)
        trajs = args.traj if args.traj else [os.path.join(HERE, f"planar_hand_seed{i}.json") for i in (1, 2, 3)]
        trajs = [t for t in trajs if os.path.exists(t)]
        if not trajs:
            print("no planar_hand trajectory found (give --traj)", file=sys.stderr)
            sys.exit(2)
        for tp in trajs:
            with open(tp) as f:
                traj = json.load(f)
            # No contact: PD tracking and joint inertia alone, at contactplan's default dt. With
            # --pd matched both engines integrate the same discretization (agreement to
            # rounding); native MuJoCo (explicit stiffness) leads by about r_dot dt.
            t2 = no_contact_variant(traj, 10.0)
            with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
                json.dump(t2, f)
                p2 = f.name
            name = os.path.basename(tp)
            o = with_dt(args, args.dt_free, "matched")
            compare_traj(o, f"{name} without contact", t2, p2, task, task_path,
                         {"joint": NO_CONTACT_MATCHED, "pos_max": 1e-12, "ang_max": 1e-12}, failures,
                         args.cp_task, cp_args)
            # The task's fingers (Kp 50 on 1e-4 kg m^2: 1.4 ms) have settled on the reference at
            # every step's end, which hides Kd and m_j; a slow, underdamped variant (joint
            # inertia 0.05: 32 ms, zeta 0.3) does not.
            slow_path = slow_task_file(task_path, args.cp_task)
            with open(slow_path, "rb") as f:
                slow = tomllib.load(f)
            with open(task_path, "rb") as f:
                slow_mj = tomllib.load(f)
            slow_mj.setdefault("dynamics", {})["second_order"] = dict(SLOW_ROBOT)
            compare_traj(o, f"{name} without contact, slow robot", t2, p2, slow_mj, slow_path,
                         {"joint": NO_CONTACT_SLOW}, failures, None, cp_args)
            os.unlink(slow_path)
            del slow
            o = with_dt(args, args.dt_free, "native")
            compare_traj(o, f"{name} without contact", t2, p2, task, task_path,
                         {"joint": NO_CONTACT_NATIVE_PER_DT * o.dt}, failures, args.cp_task, cp_args)
            os.unlink(p2)
            compare_traj(with_dt(args, args.dt_hand), f"{name} with contact", traj, tp, task, task_path,
                         PLANAR_HAND_LIMITS, failures, args.cp_task, cp_args)
    if args.scenario in ("ball_push_3d", "all"):
        task_path = args.push_task or os.path.join(HERE, "ball_push_3d.toml")
        tp = os.path.join(HERE, "ball_push_3d.json")
        with open(task_path, "rb") as f:
            task = tomllib.load(f)
        with open(tp) as f:
            traj = json.load(f)
        compare_traj(with_dt(args, args.dt_push), "ball_push_3d", traj, tp, task, task_path, BALL_PUSH_LIMITS,
                     failures, args.cp_task if args.scenario == "ball_push_3d" else None, cp_args)
    if failures:
        print("\nFAILED:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print("\nall checks passed")


# Thresholds (README.md: chosen from the measured agreement, with margin).
NO_CONTACT_MATCHED = 1e-9  # rad: identical discretizations, measured <= 1.3e-14
NO_CONTACT_SLOW = 1e-7  # rad: measured <= 6.4e-10 (MuJoCo's 1e-9 kg links couple the joints by ~1e-8)
NO_CONTACT_NATIVE_PER_DT = 10.0  # rad per s of dt: |r_dot| <= 3.5 rad/s leads by r_dot dt; measured 6.9e-3 at 1e-3
PLANAR_HAND_LIMITS = {"pos_median": 0.03, "ang_median": 0.1, "rel": (0.2, 0.05)}
BALL_PUSH_LIMITS = {"pos_max": 0.02, "ang_max": 0.1, "joint": 0.005}  # measured 7.3e-3 m, 0.031 rad, 1.1e-3 m

if __name__ == "__main__":
    main()
