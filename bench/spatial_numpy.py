"""A vectorised numpy reference of the spatial sampling kernel, to set raw samples/s
against the Rust kernel's: this is the reference for `preselect bench -s NAME` (bench/spatial-vs-numpy.sh runs both).

    python bench/spatial_numpy.py SCENARIO.toml [--seconds S | --samples N] [--batch N]
        [--dtype f32|f64] [--no-fold] [--no-keep-heap] [--seed K] [--json] [--profile]
    python bench/spatial_numpy.py SCENARIO.toml --check [SAMPLES]

It draws batches of N samples (2^16) for about S seconds (10) and prints the samples drawn,
samples/s, the feasible fraction and the rejections per test; --json adds one JSON line
{"samples", "seconds", "samples_per_second", "feasible" (a count), "feasible_fraction",
"rejected": {area, approach, floor, obstacle, self_contact} (counts), and the settings}.
Needs only numpy and the standard library (tomllib: Python 3.11+).

Each sample follows the kernel's definition (src/sampling/spatial/kernel.rs): angles uniform
within the limits; forward kinematics in the chain's normal form (every joint turns about its
own z; fixed joints and each joint's axis folded into constant origins), giving p_0 (the base
origin), p_1..p_n (the joint origins) and e (the tool point); then the tests in the kernel's
order, cheapest first: the end point's voxel must be active ("area"), S5 approach cone, S4
floor, S3 obstacles (capsules c_1..c_n against boxes, spheres and capsules), S2 self-contact
(capsule pairs at least two apart, less the allowed ones); the feasible samples' fitness
(clearance sum and least, capped, and least bending). Each test runs only on the samples still
alive (the batch is compressed after every stage), and within a test the cheap exact filters
go first, the costly distance only on what they leave: the box test runs its stages (bounds
grown by the radius, slab/separating axes, end points, the box's 12 edges) each on the
undecided rest; self-contact first drops the pairs whose bounding spheres (midpoint, half the
capsule's rigid length plus its radius) are apart, then takes Ericson's segment distance of
the candidates only. Neither filter changes a verdict.

Precision: float32 by default, like the kernel (--dtype f64 for float64); the constants
(origins in normal form, limits, radii) are computed in float64 and rounded once. Not
bit-identical with the kernel: numpy's sin/cos and operation order differ, so samples within
rounding of a test's boundary can take the other verdict.

Single-threaded: only elementwise ufuncs, take/compress and reductions are used (no BLAS call,
so OpenBLAS's threads never run) and no thread setting is made; numpy runs these on one core.
Constant folding (the default; --no-fold turns it off): terms of the FK whose constant factor
is exactly 0 or +-1 (after snapping constants within 1e-12 of them) cost no multiply, and the
first joint's frame is a constant, so the FK skips work the Rust kernel does; --no-fold
composes every 3x4 frame densely from the identity, as the kernel does. Heap: the script asks
glibc's malloc (mallopt M_TOP_PAD through ctypes) to keep freed memory; --no-keep-heap leaves
malloc alone, and each batch's temporaries are then faulted in from the kernel afresh.

The active-voxel table is exact (as src/scenario/spatial/voxels.rs): boxes overlap a voxel with
positive volume, a sphere when its centre is nearer the voxel's box than its radius, a capsule
when its segment is nearer the voxel's box than its radius (the same segment-box test as S3).

--check compares the vectorised verdicts of a few thousand samples with a plain per-sample
float64 Python translation of the kernel (its kinematics an independent 4x4 URDF chain with
Rodrigues turns about each joint's axis), checks the segment distance against brute force,
prints the FK at q = 0, and exits (status 1 on a mismatch beyond 0.1 % of the samples).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

TESTS = ("area", "approach", "floor", "obstacle", "self_contact")
# Verdict codes of the kernel (SpatialVerdict).
CODE = {"feasible": 0, "self_contact": 1, "area": 2, "obstacle": 3, "floor": 4, "approach": 5}

# ---------------------------------------------------------------------------------------
# Frames (float64, 4x4) and the URDF chain
# ---------------------------------------------------------------------------------------


def xyz_rpy(xyz, rpy) -> np.ndarray:
    """URDF origin: R = Rz(yaw) Ry(pitch) Rx(roll), then translate by xyz."""
    sr, cr = math.sin(rpy[0]), math.cos(rpy[0])
    sp, cp = math.sin(rpy[1]), math.cos(rpy[1])
    sy, cy = math.sin(rpy[2]), math.cos(rpy[2])
    t = np.eye(4)
    t[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    t[:3, 3] = xyz
    return t


def z_onto(a) -> np.ndarray:
    """A rotation taking z onto the unit vector a (as Frame::z_onto)."""
    x, y, z = a
    t = np.eye(4)
    if z > 1.0 - 1e-15:
        return t
    if z < -1.0 + 1e-15:
        t[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return t
    s = math.hypot(x, y)
    kx, ky = -y / s, x / s
    c, v = z, 1.0 - z
    t[:3, :3] = [
        [c + kx * kx * v, kx * ky * v, ky * s],
        [kx * ky * v, c + ky * ky * v, -kx * s],
        [-ky * s, kx * s, c],
    ]
    return t


def rodrigues(axis, q) -> np.ndarray:
    """A turn by q about the unit axis (for the independent reference kinematics)."""
    x, y, z = axis
    c, s, v = math.cos(q), math.sin(q), 1.0 - math.cos(q)
    t = np.eye(4)
    t[:3, :3] = [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]
    return t


def floats(s: str | None, default) -> list[float]:
    return [float(v) for v in s.split()] if s else list(default)


def read_chain(urdf: Path, base: str, tip: str):
    """The URDF joints from base to tip (walking parents up from tip), in order."""
    root = ET.parse(urdf).getroot()
    parent_of = {}
    for j in root.iter("joint"):
        child = j.find("child").get("link")
        parent_of[child] = j
    path, link = [], tip
    while link != base:
        j = parent_of.get(link)
        if j is None:
            raise SystemExit(f"{urdf}: `{tip}` does not hang below `{base}` (stops at `{link}`)")
        path.append(j)
        link = j.find("parent").get("link")
    path.reverse()
    joints = []  # dicts: kind, xyz, rpy, axis, lower, upper, name
    for j in path:
        o = j.find("origin")
        xyz = floats(o.get("xyz") if o is not None else None, [0, 0, 0])
        rpy = floats(o.get("rpy") if o is not None else None, [0, 0, 0])
        kind = j.get("type")
        d = {"name": j.get("name"), "kind": kind, "xyz": xyz, "rpy": rpy}
        if kind in ("revolute", "continuous"):
            ax = j.find("axis")
            axis = np.array(floats(ax.get("xyz") if ax is not None else None, [1, 0, 0]))
            axis = axis / np.linalg.norm(axis)
            if kind == "revolute":
                lim = j.find("limit")
                lo, hi = float(lim.get("lower")), float(lim.get("upper"))
            else:
                lo, hi = -math.pi, math.pi
            d.update(axis=axis, lower=lo, upper=hi)
        elif kind != "fixed":
            raise SystemExit(f"{urdf}: joint `{d['name']}` is {kind}: only revolute, "
                             "continuous and fixed are supported")
        joints.append(d)
    return joints


def normal_form(joints):
    """Per moving joint the constant origin O_i (fixed joints before it, its URDF origin, the
    turn putting its axis on z); then the tip frame from the last joint's turned frame."""
    origins, pending = [], np.eye(4)
    for d in joints:
        if d["kind"] == "fixed":
            pending = pending @ xyz_rpy(d["xyz"], d["rpy"])
            continue
        turn = z_onto(d["axis"])
        origins.append(pending @ xyz_rpy(d["xyz"], d["rpy"]) @ turn)
        pending = turn.T.copy()  # a pure rotation: its inverse
    return origins, pending


def reference_points(joints, q, tool):
    """Independent f64 kinematics straight from the URDF: p_0, p_1..p_n, e."""
    t, pts, i = np.eye(4), [np.zeros(3)], 0
    for d in joints:
        t = t @ xyz_rpy(d["xyz"], d["rpy"])
        if d["kind"] != "fixed":
            t = t @ rodrigues(d["axis"], q[i])
            pts.append(t[:3, 3].copy())
            i += 1
    pts.append(t[:3, :3] @ np.asarray(tool, float) + t[:3, 3])
    return pts


# ---------------------------------------------------------------------------------------
# The scenario
# ---------------------------------------------------------------------------------------


class Scenario:
    def __init__(self, path: Path):
        with open(path, "rb") as f:
            s = tomllib.load(f)
        self.name = s.get("name", path.stem)
        arm = s["arm"]
        self.joints = read_chain(path.parent / arm["urdf"], arm["base_link"], arm["tip_link"])
        moving = [d for d in self.joints if d["kind"] != "fixed"]
        n = self.n = len(moving)
        self.origins, self.tip = normal_form(self.joints)
        self.tool = np.array(arm.get("tool_offset", [0.0, 0.0, 0.0]), float)
        if "joint_limits_deg" in arm:
            lim = np.radians(np.array(arm["joint_limits_deg"], float))
            assert lim.shape == (n, 2), "joint_limits_deg: one [lo, hi] per moving joint"
        else:
            lim = np.array([[d["lower"], d["upper"]] for d in moving])
        self.limits = lim
        r = arm["link_radius"]
        self.radii = np.full(n + 1, float(r)) if np.isscalar(r) else np.array(r, float)
        assert self.radii.shape == (n + 1,), "link_radius: one, or n + 1"
        allowed = {(min(i, j), max(i, j)) for i, j in arm.get("allowed_contacts", [])}
        self.pairs = [(i, j) for i in range(n + 1) for j in range(i + 2, n + 1)
                      if (i, j) not in allowed]
        a = s["area"]
        self.area = np.array([a["x"], a["y"], a["z"]], float)  # rows [lo, hi]
        self.voxel = float(a["voxel"])
        act = s.get("active")
        self.active = np.array([act["x"], act["y"], act["z"]], float) if act else self.area
        self.boxes, self.spheres, self.capsules = [], [], []
        for o in s.get("obstacles", []):
            if "box" in o:
                b = o["box"]
                self.boxes.append(np.array([b["x"], b["y"], b["z"]], float).T)  # [lo, hi]
            elif "sphere" in o:
                self.spheres.append((np.array(o["sphere"]["center"], float),
                                     float(o["sphere"]["radius"])))
            elif "capsule" in o:
                c = o["capsule"]
                self.capsules.append((np.array(c["a"], float), np.array(c["b"], float),
                                      float(c["radius"])))
            else:
                raise SystemExit(f"obstacle {o}: needs box, sphere or capsule")
        self.n_obstacles = len(self.boxes) + len(self.spheres) + len(self.capsules)
        fe = s.get("feasibility", {})
        self.floor = fe.get("floor")
        ap = fe.get("approach")
        if ap is not None:
            ax = np.array(ap["axis"], float)
            self.approach = (ax / np.linalg.norm(ax), math.cos(math.radians(ap["within_deg"])))
        else:
            self.approach = None
        self.self_contact = fe.get("self_contact", True)
        fi = s.get("fitness")
        if fi is None:
            obst = self.n_obstacles > 0
            fi = {"clearance_sum": 1.0 if obst else 0.0, "least_bending": 0.0 if obst else 1.0}
        self.w_sum = float(fi.get("clearance_sum", 0.0))
        self.w_min = float(fi.get("clearance_min", 0.0))
        self.w_bend = float(fi.get("least_bending", 0.0))
        self.cap = float(fi.get("clearance_cap", 0.2))
        self.grid()

    def grid(self):
        """The voxel grid (x fastest, then y, then z) and its active table."""
        lo, hi, v = self.area[:, 0], self.area[:, 1], self.voxel
        self.dims = [max(1, math.ceil((h - l) / v - 1e-9)) for l, h in zip(lo, hi)]
        nx, ny, nz = self.dims
        iz, iy, ix = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
        vlo = [lo[0] + ix.ravel() * v, lo[1] + iy.ravel() * v, lo[2] + iz.ravel() * v]
        vhi = [c + v for c in vlo]
        eps = 1e-9 * max(v, 1.0)
        act = np.ones(nx * ny * nz, bool)
        for k in range(3):
            act &= (vlo[k] >= self.active[k, 0] - eps) & (vhi[k] <= self.active[k, 1] + eps)
        for b in self.boxes:
            act &= ~np.logical_and.reduce([(b[0, k] < vhi[k]) & (b[1, k] > vlo[k])
                                           for k in range(3)])
        for c, r in self.spheres:
            act &= ~(point_box_dist2(tuple(c), vlo, vhi) < r * r)
        for a, b, r in self.capsules:
            av = tuple(np.full_like(vlo[0], x) for x in a)
            bv = tuple(np.full_like(vlo[0], x) for x in b)
            act &= ~capsule_box_full(av, bv, r * r, vlo, vhi)
        self.active_table = act


# ---------------------------------------------------------------------------------------
# Geometry, vectorised: vectors are tuples of three broadcastable arrays
# ---------------------------------------------------------------------------------------


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def vsub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def clamp01(x):
    return np.minimum(np.maximum(x, 0.0), 1.0)


def seg_seg_dist2(p1, d1, a, p2, d2, e):
    """Squared distance of segments p1 + s d1 and p2 + t d2, s, t in [0, 1], a = |d1|^2,
    e = |d2|^2 (Ericson 5.1.9, the branches as np.where; a zero-length segment is its point)."""
    r = vsub(p1, p2)
    f = dot(d2, r)
    c = dot(d1, r)
    b = dot(d1, d2)
    a_s = np.where(a > 0.0, a, 1.0)
    e_pos = e > 0.0
    e_s = np.where(e_pos, e, 1.0)
    denom = a * e - b * b
    dpos = denom > 0.0
    s = np.where(dpos, clamp01((b * f - c * e) / np.where(dpos, denom, 1.0)), 0.0)
    t = (b * s + f) / e_s
    s_lo = clamp01(-c / a_s)  # t clamped to 0 (and the case e = 0)
    s = np.where(t < 0.0, s_lo, np.where(t > 1.0, clamp01((b - c) / a_s), s))
    s = np.where(e_pos, s, s_lo)
    t = np.where(e_pos, clamp01(t), 0.0)
    g = (r[0] + d1[0] * s - d2[0] * t, r[1] + d1[1] * s - d2[1] * t,
         r[2] + d1[2] * s - d2[2] * t)
    return dot(g, g)


def point_seg_dist2(p, a, d, dd):
    """Squared distance of point p to the segment a + t d, dd = |d|^2."""
    w = vsub(p, a)
    t = np.where(dd > 0.0, clamp01(dot(w, d) / np.where(dd > 0.0, dd, 1.0)), 0.0)
    g = (w[0] - d[0] * t, w[1] - d[1] * t, w[2] - d[2] * t)
    return dot(g, g)


def point_box_dist2(p, lo, hi):
    g = tuple(p[k] - np.minimum(np.maximum(p[k], lo[k]), hi[k]) for k in range(3))
    return dot(g, g)


def segment_meets_box(a, b, lo, hi):
    """Segment ab meets the box: no separating axis among the box's three and their three
    crossings with the segment (Ericson 5.3.3)."""
    ext = [(hi[k] - lo[k]) * 0.5 for k in range(3)]
    d = [(b[k] - a[k]) * 0.5 for k in range(3)]
    m = [(a[k] + b[k] - lo[k] - hi[k]) * 0.5 for k in range(3)]
    ad = [np.abs(x) for x in d]
    ok = np.abs(m[0]) <= ext[0] + ad[0]
    ok &= np.abs(m[1]) <= ext[1] + ad[1]
    ok &= np.abs(m[2]) <= ext[2] + ad[2]
    for i, j in ((1, 2), (2, 0), (0, 1)):
        ok &= np.abs(m[i] * d[j] - m[j] * d[i]) <= ext[i] * ad[j] + ext[j] * ad[i]
    return ok


def box_edges(lo, hi):
    """The box's 12 edges: start components and direction components, each stacked (12, ...)."""
    starts, dirs = [[], [], []], [[], [], []]
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        for c in range(4):
            p = [lo[0], lo[1], lo[2]]
            p[i] = lo[i] if c & 1 == 0 else hi[i]
            p[j] = lo[j] if c & 2 == 0 else hi[j]
            for x in range(3):
                starts[x].append(p[x])
                dirs[x].append(hi[k] - lo[k] if x == k else 0.0 * lo[x])
    return tuple(np.stack(s) for s in starts), tuple(np.stack(d) for d in dirs)


def capsule_box_full(a, b, r2, lo, hi):
    """Segment ab nearer the box [lo, hi] than sqrt(r2), exactly: it meets the box, or an end
    is near, or one of the 12 edges is (each stage only on the undecided rest). a, b are 1-D
    arrays of one length; lo, hi components broadcast against them."""
    hit = segment_meets_box(a, b, lo, hi)
    rest = np.flatnonzero(~hit)
    if rest.size == 0:
        return hit
    m = a[0].shape[0]

    def take(x, idx):  # per-sample values are indexed; constants (shape () or (1,)) kept
        return x[idx] if np.ndim(x) and np.shape(x)[0] == m else x

    ar, br = tuple(x[rest] for x in a), tuple(x[rest] for x in b)
    lr, hr = tuple(take(x, rest) for x in lo), tuple(take(x, rest) for x in hi)
    r2r = take(r2, rest)
    near = (point_box_dist2(ar, lr, hr) < r2r) | (point_box_dist2(br, lr, hr) < r2r)
    hit[rest[near]] = True
    far = ~near
    rest = rest[far]
    if rest.size == 0:
        return hit
    m = near.shape[0]
    ar, br = tuple(x[far] for x in ar), tuple(x[far] for x in br)
    lr, hr = tuple(take(x, far) for x in lr), tuple(take(x, far) for x in hr)
    r2r = take(r2r, far)
    es, ed = box_edges(lr, hr)
    d1 = vsub(br, ar)
    aa = dot(d1, d1)
    ee = dot(ed, ed)
    hit[rest] = (seg_seg_dist2(ar, d1, aa, es, ed, ee) < r2r).any(axis=0)
    return hit


# ---------------------------------------------------------------------------------------
# Forward kinematics over the batch, with optional constant folding
# ---------------------------------------------------------------------------------------


class Algebra:
    """Products and sums where an operand is an array or a Python float; with folding, a float
    factor 0 or +-1 or a float summand 0 costs nothing."""

    def __init__(self, fold: bool):
        self.fold = fold

    def mul(self, x, y):
        if self.fold:
            if isinstance(y, float):
                x, y = y, x
            if isinstance(x, float):
                if isinstance(y, float):
                    return x * y
                if x == 0.0:
                    return 0.0
                if x == 1.0:
                    return y
                if x == -1.0:
                    return -y
        return x * y

    def add(self, x, y, sign=1.0):
        if self.fold:
            if isinstance(y, float) and y == 0.0:
                return x
            if isinstance(x, float) and x == 0.0:
                return y if sign > 0 else self.mul(-1.0, y)
        return x + y if sign > 0 else x - y

    def lin(self, xs, cs, const=0.0):
        """sum_k xs[k] * cs[k] + const, cs Python floats (the constants)."""
        acc = None
        for x, c in zip(xs, cs):
            if self.fold and c == 0.0:
                continue
            if acc is None:
                acc = self.mul(x, c)
            elif self.fold and c == 1.0:
                acc = self.add(acc, x)
            elif self.fold and c == -1.0:
                acc = self.add(acc, x, -1.0)
            else:
                acc = self.add(acc, self.mul(x, c))
        if acc is None:
            return const
        return self.add(acc, const)


def snap(m: np.ndarray) -> list[list[float]]:
    out = m.copy()
    for v in (0.0, 1.0, -1.0):
        out[np.abs(out - v) < 1e-12] = v
    return [[float(x) for x in row] for row in out]


class Kernel:
    def __init__(self, sc: Scenario, dtype, fold: bool):
        self.sc, self.dt, self.alg = sc, np.dtype(dtype), Algebra(fold)
        self.fold = fold
        dt = self.dt
        self.O = [snap(o[:3, :4]) for o in sc.origins]
        tipv = sc.tip[:3, :3] @ sc.tool + sc.tip[:3, 3]  # the tool point in the last frame
        self.tipv = [float(x) for x in snap(tipv[None, :])[0]]
        self.lo = sc.limits[:, 0].astype(dt)[:, None]
        self.width = (sc.limits[:, 1] - sc.limits[:, 0]).astype(dt)[:, None]
        mid = (sc.limits[:, 0] + sc.limits[:, 1]) / 2
        self.mid = mid.astype(dt)[:, None]
        self.inv_half = (2.0 / (sc.limits[:, 1] - sc.limits[:, 0])).astype(dt)[:, None]
        self.origin = [float(dt.type(x)) for x in sc.area[:, 0]]
        self.inv_voxel = float(dt.type(1.0 / sc.voxel))
        self.table = sc.active_table
        n = sc.n
        if sc.floor is not None:
            self.floor_reach = (sc.floor + sc.radii[1:]).astype(dt)[:, None]
        rm = sc.radii[1:]  # c_1..c_n
        const = lambda v: tuple(float(dt.type(x)) for x in v)  # noqa: E731
        # Boxes: lo, hi (each component an array of one), and per capsule k and axis
        # lo - r_k and hi + r_k, (n, 3, 1), for the bounds filter.
        self.boxes = [(tuple(np.array([v], dt) for v in b[0]),
                       tuple(np.array([v], dt) for v in b[1]),
                       (b[0][None, :] - rm[:, None]).astype(dt)[..., None],
                       (b[1][None, :] + rm[:, None]).astype(dt)[..., None])
                      for b in sc.boxes]
        self.r2_moving = (rm ** 2).astype(dt)
        self.spheres = [(const(c), ((rm + R) ** 2).astype(dt)[:, None]) for c, R in sc.spheres]
        self.capsules = [(const(a), const(b - a), float(dt.type((b - a) @ (b - a))),
                          ((rm + R) ** 2).astype(dt)[:, None]) for a, b, R in sc.capsules]
        I = np.array([i for i, _ in sc.pairs], int)
        J = np.array([j for _, j in sc.pairs], int)
        self.I, self.J = I, J
        self.reach2 = ((sc.radii[I] + sc.radii[J]) ** 2).astype(dt)[:, None] if len(I) else None
        # The capsules' rigid lengths (the same in every pose), for the bounding spheres of the
        # self-contact prefilter, with a margin far above the rounding of either precision.
        p0 = reference_points(sc.joints, np.zeros(n), sc.tool)
        length = np.array([np.linalg.norm(p0[k + 1] - p0[k]) for k in range(n + 1)])
        bound = (length[I] + length[J]) / 2 + sc.radii[I] + sc.radii[J] if len(I) else 0.0
        self.sphere2 = ((bound * (1 + 1e-4) + 1e-6) ** 2).astype(dt)[:, None] if len(I) else None
        if sc.approach is not None:
            self.axis = [float(dt.type(x)) for x in sc.approach[0]]
            self.cos = float(dt.type(sc.approach[1]))

    def draw(self, rng, m):
        q = rng.random((self.sc.n, m), dtype=self.dt)
        q *= self.width
        q += self.lo
        return q

    def fk(self, q):
        """P (3, n + 2, m), component-major: p_0 = 0, p_1..p_n, e."""
        n, m, alg = self.sc.n, q.shape[1], self.alg
        S, C = np.sin(q), np.cos(q)
        P = np.empty((3, n + 2, m), self.dt)
        P[:, 0] = 0.0
        if self.fold:
            R = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
            t = [0.0, 0.0, 0.0]
        else:
            one, zero = np.ones(m, self.dt), np.zeros(m, self.dt)
            R = [[one, zero, zero], [zero, one, zero], [zero, zero, one]]
            t = [zero, zero, zero]
        for i in range(n):
            O = self.O[i]
            cols = [[O[0][b], O[1][b], O[2][b]] for b in range(4)]
            # T_{i-1} . O_i: rotation rows times O's columns, translation R o_t + t.
            t = [alg.add(alg.lin(R[a], cols[3]), t[a]) for a in range(3)]
            R = [[alg.lin(R[a], cols[b]) for b in range(3)] for a in range(3)]
            # . Rz(q_i): columns 0 and 1 mixed.
            s, c = S[i], C[i]
            for a in range(3):
                x0, x1 = R[a][0], R[a][1]
                R[a][0] = alg.add(alg.mul(x0, c), alg.mul(x1, s))
                R[a][1] = alg.add(alg.mul(x1, c), alg.mul(x0, s), -1.0)
            for a in range(3):
                P[a, i + 1] = t[a]
        for a in range(3):
            P[a, n + 1] = alg.lin(R[a], self.tipv, t[a])
        return P

    def run(self, q, track=False, prof=None):
        """Verdict counts of the batch q (n, m), the feasible samples' fitness, and with track the
        verdict code of every sample; prof (a dict) collects seconds per stage."""
        clock = [time.perf_counter()]
        sc, n = self.sc, self.sc.n
        counts = dict.fromkeys(TESTS, 0)
        ids = np.arange(q.shape[1]) if track else None
        verdict = np.zeros(q.shape[1], np.int8) if track else None

        def stage(name, keep, P, q, ids):
            """Compress everything to the samples that pass."""
            counts[name] += int(keep.size - np.count_nonzero(keep))
            if track:
                verdict[ids[~keep]] = CODE[name]
                ids = ids[keep]
            if prof is not None:
                now = time.perf_counter()
                prof[name] = prof.get(name, 0.0) + now - clock[0]
                clock[0] = now
            return (P.compress(keep, axis=2), q.compress(keep, axis=1), ids)

        P = self.fk(q)
        if prof is not None:
            now = time.perf_counter()
            prof["fk"] = prof.get("fk", 0.0) + now - clock[0]
            clock[0] = now
        # Area: the end point's voxel, inside the grid and active.
        ex = P[:, n + 1]
        nx, ny, nz = sc.dims
        ok, index = None, None
        for k, dim, stride in ((0, nx, 1), (1, ny, nx), (2, nz, nx * ny)):
            f = np.floor((ex[k] - self.origin[k]) * self.inv_voxel)
            inside = (f >= 0.0) & (f < dim)
            ok = inside if ok is None else ok & inside
            with np.errstate(invalid="ignore"):
                c = f.astype(np.int32)  # garbage outside the grid, masked below
            index = c if index is None else index + c * stride
        ok &= self.table.take(np.where(ok, index, 0))
        P, q, ids = stage("area", ok, P, q, ids)

        if sc.approach is not None and q.shape[1]:
            d = tuple(P[k, n + 1] - P[k, n] for k in range(3))
            ok = dot(d, self.axis) >= self.cos * np.sqrt(dot(d, d))
            P, q, ids = stage("approach", ok, P, q, ids)

        if sc.floor is not None and q.shape[1]:
            z = P[2, 1:]  # z of p_1..p_n, e
            ok = ~(np.minimum(z[:-1], z[1:]) < self.floor_reach).any(axis=0)
            P, q, ids = stage("floor", ok, P, q, ids)

        if sc.n_obstacles and q.shape[1]:
            m = q.shape[1]
            a = (P[0, 1:n + 1], P[1, 1:n + 1], P[2, 1:n + 1])  # c_1..c_n, (n, m) each
            b = (P[0, 2:], P[1, 2:], P[2, 2:])
            flat = (P[0].ravel(), P[1].ravel(), P[2].ravel())  # point i of sample s: i m + s
            hit = np.zeros((n, m), bool)
            for lo, hi, lor, hir in self.boxes:
                # The capsule's bounds, grown by its radius, must overlap the box.
                near = ~hit
                for k in range(3):
                    near &= np.maximum(a[k], b[k]) >= lor[:, k]
                    near &= np.minimum(a[k], b[k]) <= hir[:, k]
                f = np.flatnonzero(near)  # (k - 1) m + s for capsule k
                if f.size:
                    hit.ravel()[f] = capsule_box_full(tuple(x.take(f + m) for x in flat),
                                                      tuple(x.take(f + 2 * m) for x in flat),
                                                      self.r2_moving.take(f // m), lo, hi)
            if self.spheres or self.capsules:
                d = vsub(b, a)
                dd = dot(d, d)
                for c, reach2 in self.spheres:
                    hit |= point_seg_dist2(c, a, d, dd) < reach2
                for c0, cd, cdd, reach2 in self.capsules:
                    hit |= seg_seg_dist2(a, d, dd, c0, cd, cdd) < reach2
            P, q, ids = stage("obstacle", ~hit.any(axis=0), P, q, ids)

        if sc.self_contact and self.reach2 is not None and q.shape[1]:
            m = q.shape[1]
            D = P[:, 1:] - P[:, :-1]  # c_0..c_n, (3, n + 1, m)
            # Exact prefilter: capsules whose bounding spheres (about the segment's midpoint,
            # radius half the rigid length plus the capsule's) are apart cannot meet.
            mid = P[:, :-1] + 0.5 * D
            g = mid[:, self.I] - mid[:, self.J]  # (3, pairs, m)
            cand = g[0] * g[0] + g[1] * g[1] + g[2] * g[2] < self.sphere2
            f = np.flatnonzero(cand)  # pair m + s
            hit = np.zeros(m, bool)
            if f.size:
                pp = f // m
                mm = f - pp * m
                fi, fj = self.I.take(pp) * m + mm, self.J.take(pp) * m + mm
                Pf = (P[0, :-1].ravel(), P[1, :-1].ravel(), P[2, :-1].ravel())
                Df = (D[0].ravel(), D[1].ravel(), D[2].ravel())
                p1, d1 = tuple(x.take(fi) for x in Pf), tuple(x.take(fi) for x in Df)
                p2, d2 = tuple(x.take(fj) for x in Pf), tuple(x.take(fj) for x in Df)
                dist2 = seg_seg_dist2(p1, d1, dot(d1, d1), p2, d2, dot(d2, d2))
                hit[mm[dist2 < self.reach2.take(pp)]] = True
            P, q, ids = stage("self_contact", ~hit, P, q, ids)

        fit = self.fitness(P, q)
        if prof is not None:
            prof["fitness"] = prof.get("fitness", 0.0) + time.perf_counter() - clock[0]
        return counts, fit, verdict

    def fitness(self, P, q):
        sc, n = self.sc, self.sc.n
        m = q.shape[1]
        if m == 0:
            return np.zeros(0, self.dt)
        u = (q - self.mid) * self.inv_half
        bend = (u * u).sum(axis=0)
        if not sc.n_obstacles:
            return -sc.w_bend * bend
        x = (P[0, 1:], P[1, 1:], P[2, 1:])  # p_1..p_n, e: (n + 1, m)
        d = np.full((n + 1, m), sc.cap, self.dt)
        for lo, hi, _, _ in self.boxes:
            np.minimum(d, np.sqrt(point_box_dist2(x, lo, hi)), out=d)
        for c, R in sc.spheres:
            g = vsub(x, tuple(float(v) for v in c))
            np.minimum(d, np.maximum(np.sqrt(dot(g, g)) - R, 0.0), out=d)
        for (c0, cd, cdd, _), (_, _, R) in zip(self.capsules, sc.capsules):
            np.minimum(d, np.maximum(np.sqrt(point_seg_dist2(x, c0, cd, cdd)) - R, 0.0), out=d)
        return sc.w_sum * d.sum(axis=0) + sc.w_min * d.min(axis=0) - sc.w_bend * bend


# ---------------------------------------------------------------------------------------
# A plain per-sample float64 translation of the kernel, for --check
# ---------------------------------------------------------------------------------------


def s_dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def s_sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def s_clamp(v):
    return min(max(v, 0.0), 1.0)


def s_seg_seg(p1, q1, p2, q2):
    d1, d2, r = s_sub(q1, p1), s_sub(q2, p2), s_sub(p1, p2)
    a, e, f = s_dot(d1, d1), s_dot(d2, d2), s_dot(d2, r)
    s = t = 0.0
    if a <= 0 and e <= 0:
        return s_dot(r, r)
    if a <= 0:
        t = s_clamp(f / e)
    else:
        c = s_dot(d1, r)
        if e <= 0:
            s = s_clamp(-c / a)
        else:
            b = s_dot(d1, d2)
            denom = a * e - b * b
            if denom > 0:
                s = s_clamp((b * f - c * e) / denom)
            t = (b * s + f) / e
            if t < 0:
                t, s = 0.0, s_clamp(-c / a)
            elif t > 1:
                t, s = 1.0, s_clamp((b - c) / a)
    g = [p1[k] + d1[k] * s - p2[k] - d2[k] * t for k in range(3)]
    return s_dot(g, g)


def s_point_seg(p, a, b):
    d, w = s_sub(b, a), s_sub(p, a)
    dd = s_dot(d, d)
    t = s_clamp(s_dot(w, d) / dd) if dd > 0 else 0.0
    g = [p[k] - a[k] - d[k] * t for k in range(3)]
    return s_dot(g, g)


def s_point_box(p, lo, hi):
    g = [p[k] - min(max(p[k], lo[k]), hi[k]) for k in range(3)]
    return s_dot(g, g)


def s_capsule_box(a, b, r, lo, hi):
    """Exact: a sampled-free translation of capsule_meets_box (geometry/capsule.rs)."""
    for k in range(3):
        if max(a[k], b[k]) < lo[k] - r or min(a[k], b[k]) > hi[k] + r:
            return False
    e = [(hi[k] - lo[k]) / 2 for k in range(3)]
    d = [(b[k] - a[k]) / 2 for k in range(3)]
    m = [(a[k] + b[k] - lo[k] - hi[k]) / 2 for k in range(3)]
    ad = [abs(x) for x in d]
    sep = any(abs(m[k]) > e[k] + ad[k] for k in range(3)) or any(
        abs(m[i] * d[j] - m[j] * d[i]) > e[i] * ad[j] + e[j] * ad[i]
        for i, j in ((1, 2), (2, 0), (0, 1)))
    if not sep:
        return True
    r2 = r * r
    if s_point_box(a, lo, hi) < r2 or s_point_box(b, lo, hi) < r2:
        return True
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        for c in range(4):
            p = list(lo)
            p[i] = lo[i] if c & 1 == 0 else hi[i]
            p[j] = lo[j] if c & 2 == 0 else hi[j]
            q = list(p)
            q[k] = hi[k]
            if s_seg_seg(a, b, p, q) < r2:
                return True
    return False


def scalar_verdict(sc: Scenario, q) -> int:
    pts = [list(p) for p in reference_points(sc.joints, q, sc.tool)]
    n, e = sc.n, pts[-1]
    c = []
    for k in range(3):
        f = math.floor((e[k] - sc.area[k, 0]) / sc.voxel)
        if not 0 <= f < sc.dims[k]:
            return CODE["area"]
        c.append(f)
    nx, ny, _ = sc.dims
    if not sc.active_table[(c[2] * ny + c[1]) * nx + c[0]]:
        return CODE["area"]
    if sc.approach is not None:
        d = s_sub(e, pts[n])
        if s_dot(d, list(sc.approach[0])) < sc.approach[1] * math.sqrt(s_dot(d, d)):
            return CODE["approach"]
    r = sc.radii
    if sc.floor is not None:
        for k in range(1, n + 1):
            if min(pts[k][2], pts[k + 1][2]) < sc.floor + r[k]:
                return CODE["floor"]
    for k in range(1, n + 1):
        a, b = pts[k], pts[k + 1]
        for box in sc.boxes:
            if s_capsule_box(a, b, r[k], list(box[0]), list(box[1])):
                return CODE["obstacle"]
        for cen, R in sc.spheres:
            if s_point_seg(list(cen), a, b) < (r[k] + R) ** 2:
                return CODE["obstacle"]
        for ca, cb, R in sc.capsules:
            if s_seg_seg(a, b, list(ca), list(cb)) < (r[k] + R) ** 2:
                return CODE["obstacle"]
    if sc.self_contact:
        for i, j in sc.pairs:
            if s_seg_seg(pts[i], pts[i + 1], pts[j], pts[j + 1]) < (r[i] + r[j]) ** 2:
                return CODE["self_contact"]
    return CODE["feasible"]


def check(sc: Scenario, kern: Kernel, samples: int, seed: int) -> int:
    q0 = np.zeros(sc.n)
    ref0 = reference_points(sc.joints, q0, sc.tool)
    vec0 = kern.fk(np.zeros((sc.n, 1), kern.dt))[:, :, 0].T
    print(f"FK at q = 0: e = {np.round(ref0[-1], 6).tolist()} (reference), "
          f"{np.round(vec0[-1].astype(float), 6).tolist()} (vectorised)")
    rng = np.random.default_rng(seed)
    q = kern.draw(rng, samples)
    P = kern.fk(q)
    err = 0.0
    for s in range(min(samples, 2000)):
        ref = np.array(reference_points(sc.joints, q[:, s].astype(float), sc.tool))
        err = max(err, float(np.abs(ref - P[:, :, s].T.astype(float)).max()))
    print(f"FK, {min(samples, 2000)} random poses: max |vectorised - reference| = {err:.3g}")
    # Segment distances against brute force on random and degenerate segments.
    srng = np.random.default_rng(seed + 1)
    worst = 0.0
    for trial in range(300):
        p1, q1, p2, q2 = (srng.normal(size=3) for _ in range(4))
        if trial % 5 == 0:
            q1 = p1.copy()
        if trial % 7 == 0:
            q2 = p2.copy()
        if trial % 11 == 0:
            q2 = p2 + (q1 - p1) * 0.7  # parallel
        s = np.linspace(0, 1, 401)
        brute = np.min((((p1 + np.outer(s, q1 - p1))[:, None, :]
                         - (p2 + np.outer(s, q2 - p2))[None, :, :]) ** 2).sum(-1))
        d1, d2 = q1 - p1, q2 - p2
        v = float(seg_seg_dist2(tuple(p1), tuple(d1), d1 @ d1, tuple(p2), tuple(d2), d2 @ d2))
        sv = s_seg_seg(list(p1), list(q1), list(p2), list(q2))
        if v > brute + 1e-9 or abs(v - sv) > 1e-9:
            print(f"seg-seg mismatch: vectorised {v}, scalar {sv}, brute {brute}")
            return 1
        worst = max(worst, brute - v)
    print(f"seg-seg, 300 segment pairs: vectorised = scalar, brute force above by <= {worst:.2g}")
    t0 = time.perf_counter()
    _, _, verdict = kern.run(q, track=True)
    ref = np.array([scalar_verdict(sc, q[:, s].astype(float)) for s in range(samples)])
    names = {v: k for k, v in CODE.items()}
    bad = np.flatnonzero(verdict != ref)
    print(f"verdicts, {samples} samples ({time.perf_counter() - t0:.1f} s): "
          f"{bad.size} differ from the float64 per-sample translation")
    hist = {names[c]: int((ref == c).sum()) for c in sorted(set(ref.tolist()))}
    print(f"  reference verdicts: {hist}")
    for s in bad[:10]:
        print(f"  sample {s}: vectorised {names[int(verdict[s])]}, reference {names[int(ref[s])]}")
    return 0 if bad.size <= max(2, samples // 1000) else 1


# ---------------------------------------------------------------------------------------


def keep_heap() -> bool:
    """Ask glibc's malloc to keep 256 MB at the heap's top instead of handing freed memory back
    to the kernel after every batch (M_TOP_PAD): without it each batch's temporaries are faulted
    in afresh, which cost about half the run time where this was written."""
    try:
        import ctypes
        return bool(ctypes.CDLL("libc.so.6").mallopt(-2, 256 << 20))  # M_TOP_PAD
    except (OSError, AttributeError):
        return False


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--seconds", type=float, default=10.0, help="wall time to run (default 10)")
    ap.add_argument("--samples", type=int, help="run this many samples instead (whole batches)")
    ap.add_argument("--batch", type=int, default=1 << 16, help="samples per batch (2^16)")
    ap.add_argument("--dtype", choices=("f32", "f64"), default="f32")
    ap.add_argument("--no-fold", action="store_true", help="dense FK, no constant folding")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="also print one JSON line")
    ap.add_argument("--profile", action="store_true", help="print milliseconds per stage")
    ap.add_argument("--no-keep-heap", action="store_true",
                    help="leave malloc's trimming as it is (see keep_heap)")
    ap.add_argument("--check", type=int, nargs="?", const=5000, metavar="SAMPLES",
                    help="check against a per-sample float64 translation, then exit")
    a = ap.parse_args()
    heap = False if a.no_keep_heap else keep_heap()
    sc = Scenario(a.scenario)
    dtype = np.float32 if a.dtype == "f32" else np.float64
    kern = Kernel(sc, dtype, fold=not a.no_fold)
    if a.check:
        return check(sc, kern, a.check, a.seed)

    rng = np.random.default_rng(a.seed)
    kern.run(kern.draw(rng, min(a.batch, 4096)))  # warm-up, not counted
    counts = dict.fromkeys(TESTS, 0)
    samples = feasible = 0
    best, fit_sum = -math.inf, 0.0
    prof = {} if a.profile else None
    batches = 0
    t0 = time.perf_counter()
    while True:
        if prof is not None:
            t1 = time.perf_counter()
        q = kern.draw(rng, a.batch)
        if prof is not None:
            prof["draw"] = prof.get("draw", 0.0) + time.perf_counter() - t1
        c, fit, _ = kern.run(q, prof=prof)
        batches += 1
        for k in TESTS:
            counts[k] += c[k]
        samples += a.batch
        feasible += fit.size
        if fit.size:
            best = max(best, float(fit.max()))
            fit_sum += float(fit.sum(dtype=np.float64))
        elapsed = time.perf_counter() - t0
        if (a.samples is not None and samples >= a.samples) or (
                a.samples is None and elapsed >= a.seconds):
            break
    rate = samples / elapsed
    print(f"{sc.name}: {sc.n} joints, {len(sc.pairs)} self-contact pairs, "
          f"{sc.n_obstacles} obstacles, {int(sc.active_table.sum())}/{sc.active_table.size} "
          f"active voxels; numpy {np.__version__}, {a.dtype}, batch {a.batch}, "
          f"{'dense FK' if a.no_fold else 'folded FK'}, heap {'kept' if heap else 'trimmed'}")
    print(f"samples drawn   {samples}")
    print(f"seconds         {elapsed:.3f}")
    print(f"samples/s       {rate:,.0f}")
    print(f"feasible        {feasible} ({feasible / samples:.4%})")
    for k in TESTS:
        print(f"rejected {k:<13} {counts[k]:>10} ({counts[k] / samples:.4%})")
    if feasible:
        print(f"fitness         best {best:.4f}, mean {fit_sum / feasible:.4f}")
    if prof:
        per = ", ".join(f"{k} {v / batches * 1e3:.2f}" for k, v in prof.items())
        print(f"ms per batch    {per}")
    if a.json:
        print(json.dumps({
            "scenario": sc.name, "samples": samples, "seconds": round(elapsed, 4),
            "samples_per_second": round(rate, 1), "feasible": feasible,
            "feasible_fraction": feasible / samples, "rejected": counts,
            "dtype": a.dtype, "batch": a.batch, "fold": not a.no_fold, "keep_heap": heap,
        }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
