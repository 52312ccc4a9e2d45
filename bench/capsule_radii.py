#!/usr/bin/env python3
"""Covering capsule radii for a serial arm described by a plain URDF.

Usage:
    python bench/capsule_radii.py ROBOT.urdf MESHDIR [--base LINK] [--tip LINK]
                                  [--tool X Y Z] [--samples N] [--seed S]
                                  [--round-mm MM]

Needs only numpy (pip install numpy). Reads the URDF with the standard
library's XML parser and the collision meshes (binary/ASCII STL, OBJ, and
simple COLLADA .dae) from MESHDIR. A mesh filename such as
``package://pkg/meshes/collision/link0.stl`` is looked up as MESHDIR/pkg/
meshes/collision/link0.stl, then MESHDIR/meshes/collision/link0.stl, ...,
MESHDIR/link0.stl, then by its base name anywhere below MESHDIR.

Collision model (the one preselect uses). The chain from the base link to the
tip link has n movable joints; fixed joints are folded into the next
transform. With T_i the world transform of joint i's child frame ("link i"),
p_0 = base origin, p_i = translation of T_i, e = the tip link's origin, or
the point --tool X Y Z in the tip link's frame (the scenario's tool_offset):

    c_0 = [p_0, p_1]   rigid in the base link's frame
    c_i = [p_i, p_{i+1}] for i = 1..n-1, rigid in link i's frame
    c_n = [p_n, e]     rigid in link n's frame

The covering radius r_i is the largest distance from any collision-mesh vertex
of link i (plus every link fixed to it, i.e. reachable through fixed joints)
to the segment c_i, in link i's frame (collision <origin> and mesh scale
applied). Distance to a segment is convex, so the maximum over a triangle mesh
(surface or solid) is attained at a vertex: the vertex maximum is exact.

Printed (markdown): the radius table (exact and rounded up to --round-mm),
joint limits in degrees, zero-configuration points, reach bounds, and the
pair analysis for non-adjacent capsules. For capsules c_i and c_j (j >= i+2)
the segments are joined by the chain c_{i+1} .. c_{j-1}, so in every pose
dist(c_i, c_j) <= L = len(c_{i+1}) + ... + len(c_{j-1}); if L < r_i + r_j
the two capsules overlap in every pose ("always", a proof). Independently,
N random poses within the joint limits are sampled and the segment distance
is compared with r_i + r_j ("touch in all / some / no samples").
"""

import argparse
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np


# --------------------------------------------------------------------------
# small SE(3) helpers
# --------------------------------------------------------------------------

def rpy_matrix(r, p, y):
    """URDF fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def make_tf(xyz, rpy):
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(*rpy)
    t[:3, 3] = xyz
    return t


def floats(text, n, default):
    if text is None:
        return list(default)
    vals = [float(v) for v in text.split()]
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return vals


def parse_origin(elem):
    o = elem.find("origin") if elem is not None else None
    if o is None:
        return np.eye(4), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    xyz = floats(o.get("xyz"), 3, (0, 0, 0))
    rpy = floats(o.get("rpy"), 3, (0, 0, 0))
    return make_tf(xyz, rpy), tuple(xyz), tuple(rpy)


def axis_angle_batch(axis, q):
    """Rotation matrices about unit `axis` for every angle in q: (N,3,3)."""
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s = np.sin(q)[:, None, None]
    c = np.cos(q)[:, None, None]
    return np.eye(3)[None] + s * kx[None] + (1 - c) * (kx @ kx)[None]


# --------------------------------------------------------------------------
# URDF
# --------------------------------------------------------------------------

class Joint:
    def __init__(self, e):
        self.name = e.get("name")
        self.type = e.get("type")
        self.parent = e.find("parent").get("link")
        self.child = e.find("child").get("link")
        self.origin, self.xyz, self.rpy = parse_origin(e)
        a = e.find("axis")
        self.axis = floats(a.get("xyz") if a is not None else None, 3, (1, 0, 0))
        lim = e.find("limit")
        self.lower = float(lim.get("lower", "nan")) if lim is not None else float("nan")
        self.upper = float(lim.get("upper", "nan")) if lim is not None else float("nan")


class Collision:
    def __init__(self, e):
        self.origin, _, _ = parse_origin(e)
        g = e.find("geometry")
        self.kind = None
        self.filename = None
        self.scale = (1.0, 1.0, 1.0)
        self.params = {}
        for child in list(g) if g is not None else []:
            self.kind = child.tag
            if child.tag == "mesh":
                self.filename = child.get("filename")
                self.scale = tuple(floats(child.get("scale"), 3, (1, 1, 1)))
            else:
                self.params = dict(child.attrib)
            break


def load_urdf(path):
    root = ET.parse(path).getroot()
    if root.tag != "robot":
        raise SystemExit(f"{path}: root element is <{root.tag}>, not <robot>")
    links = {}
    for le in root.findall("link"):
        links[le.get("name")] = [Collision(c) for c in le.findall("collision")]
    joints = [Joint(je) for je in root.findall("joint")]
    return root.get("name"), links, joints


def chain_between(joints, base, tip):
    by_child = {j.child: j for j in joints}
    path = []
    link = tip
    while link != base:
        if link not in by_child:
            raise SystemExit(f"tip {tip!r} does not descend from base {base!r}")
        j = by_child[link]
        path.append(j)
        link = j.parent
    return path[::-1]


def default_base_tip(links, joints):
    children = {j.child for j in joints}
    roots = [l for l in links if l not in children]
    if len(roots) != 1:
        raise SystemExit(f"cannot choose a base link, roots: {roots}; use --base")
    base = roots[0]
    by_parent = {}
    for j in joints:
        by_parent.setdefault(j.parent, []).append(j)
    link = base
    while by_parent.get(link):
        nxt = by_parent[link]
        if len(nxt) > 1:
            raise SystemExit(f"link {link!r} branches ({[j.child for j in nxt]}); use --tip")
        link = nxt[0].child
    return base, link


def fixed_descendants(link, joints):
    """Links rigidly attached to `link` (through fixed joints only), with the
    transform from `link`'s frame to each of them."""
    out = [(link, np.eye(4))]
    stack = [(link, np.eye(4))]
    while stack:
        l, t = stack.pop()
        for j in joints:
            if j.parent == l and j.type == "fixed":
                tt = t @ j.origin
                out.append((j.child, tt))
                stack.append((j.child, tt))
    return out


# --------------------------------------------------------------------------
# meshes
# --------------------------------------------------------------------------

def read_stl(path):
    data = open(path, "rb").read()
    if len(data) >= 84:
        n = int.from_bytes(data[80:84], "little")
        if 84 + 50 * n == len(data):
            rec = np.frombuffer(data, dtype=np.dtype([
                ("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]),
                count=n, offset=84)
            return rec["v"].reshape(-1, 3).astype(float)
    verts = []
    for line in data.decode("ascii", "replace").splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[0] == "vertex":
            verts.append([float(x) for x in parts[1:]])
    if not verts:
        raise SystemExit(f"{path}: neither a binary STL nor an ASCII STL with vertices")
    return np.array(verts, float)


def read_obj(path):
    verts = []
    with open(path, "r", errors="replace") as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 4 and parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]])
    return np.array(verts, float)


def read_dae(path):
    """COLLADA: POSITION sources of every instanced geometry, node <matrix>
    transforms and <unit meter> applied. Other node transform elements
    (translate/rotate/scale) are not implemented and stop the script."""
    tree = ET.parse(path)
    r = tree.getroot()
    ns = r.tag[: r.tag.index("}") + 1] if r.tag.startswith("{") else ""
    unit = r.find(f"{ns}asset/{ns}unit")
    meter = float(unit.get("meter", "1")) if unit is not None else 1.0
    up = r.find(f"{ns}asset/{ns}up_axis")
    if up is not None and up.text.strip() not in ("Z_UP", "Y_UP"):
        raise SystemExit(f"{path}: up_axis {up.text} not handled")
    if up is not None and up.text.strip() == "Y_UP":
        print(f"warning: {path} is Y_UP; vertices taken as stored (URDF loaders differ)",
              file=sys.stderr)
    geoms = {}
    for g in r.iter(f"{ns}geometry"):
        mesh = g.find(f"{ns}mesh")
        if mesh is None:
            continue
        sources = {s.get("id"): s for s in mesh.findall(f"{ns}source")}
        pos = None
        vtx = mesh.find(f"{ns}vertices")
        if vtx is not None:
            for inp in vtx.findall(f"{ns}input"):
                if inp.get("semantic") == "POSITION":
                    pos = sources.get(inp.get("source").lstrip("#"))
        if pos is None:
            continue
        arr = np.array(pos.find(f"{ns}float_array").text.split(), float).reshape(-1, 3)
        geoms[g.get("id")] = arr
    out = []

    def walk(node, t):
        for tag in ("translate", "rotate", "scale", "lookat", "skew"):
            if node.find(f"{ns}{tag}") is not None:
                raise SystemExit(f"{path}: node <{tag}> transforms not implemented")
        m = node.find(f"{ns}matrix")
        if m is not None:
            t = t @ np.array(m.text.split(), float).reshape(4, 4)
        for ig in node.findall(f"{ns}instance_geometry"):
            arr = geoms.get(ig.get("url").lstrip("#"))
            if arr is not None:
                out.append(arr @ t[:3, :3].T + t[:3, 3])
        for ch in node.findall(f"{ns}node"):
            walk(ch, t)

    scenes = list(r.iter(f"{ns}visual_scene"))
    if scenes:
        for n in scenes[0].findall(f"{ns}node"):
            walk(n, np.eye(4))
    else:
        out = list(geoms.values())
    if not out:
        raise SystemExit(f"{path}: no geometry found")
    return np.concatenate(out) * meter


def resolve_mesh(filename, meshdir):
    name = filename
    for scheme in ("package://", "file://", "model://"):
        if name.startswith(scheme):
            name = name[len(scheme):]
    parts = [p for p in name.replace("\\", "/").split("/") if p not in ("", ".")]
    for k in range(len(parts)):
        cand = os.path.join(meshdir, *parts[k:])
        if os.path.isfile(cand):
            return cand
    hits = []
    for dirpath, _, files in os.walk(meshdir):
        if parts[-1] in files:
            hits.append(os.path.join(dirpath, parts[-1]))
    if len(hits) == 1:
        return hits[0]
    if not hits:
        raise SystemExit(f"mesh {filename!r} not found under {meshdir}")
    raise SystemExit(f"mesh {filename!r}: several candidates {hits}")


def read_mesh(path):
    ext = os.path.splitext(path)[1].lower()
    if ext == ".stl":
        return read_stl(path)
    if ext == ".obj":
        return read_obj(path)
    if ext == ".dae":
        return read_dae(path)
    raise SystemExit(f"{path}: unsupported mesh type {ext}")


def primitive_points(col):
    """Points whose distance maximum bounds the primitive (exact for box and
    sphere; cylinder rim sampled at 720 points, error < r*(1-cos(0.25deg)))."""
    p = col.params
    if col.kind == "box":
        sx, sy, sz = floats(p["size"], 3, None)
        c = np.array([[x, y, z] for x in (-sx / 2, sx / 2)
                      for y in (-sy / 2, sy / 2) for z in (-sz / 2, sz / 2)])
        return c, 0.0
    if col.kind == "sphere":
        return np.zeros((1, 3)), float(p["radius"])
    if col.kind in ("cylinder", "capsule"):
        r, l = float(p["radius"]), float(p["length"])
        a = np.linspace(0, 2 * np.pi, 720, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], 1)
        if col.kind == "cylinder":
            pts = [np.column_stack([ring, np.full(len(a), z)]) for z in (-l / 2, l / 2)]
            return np.concatenate(pts), 0.0
        return np.array([[0, 0, -l / 2], [0, 0, l / 2]]), r
    raise SystemExit(f"unsupported collision geometry <{col.kind}>")


# --------------------------------------------------------------------------
# distances
# --------------------------------------------------------------------------

def point_segment_dist(v, a, b):
    d = b - a
    dd = float(d @ d)
    if dd == 0.0:
        return np.linalg.norm(v - a, axis=1)
    t = np.clip(((v - a) @ d) / dd, 0.0, 1.0)
    return np.linalg.norm(v - (a + t[:, None] * d), axis=1)


def segment_segment_dist(p1, q1, p2, q2):
    """Batched closest distance between segments [p1,q1] and [p2,q2], (N,3)
    each (Ericson, Real-Time Collision Detection, 5.1.9)."""
    eps = 1e-12
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    s = np.zeros_like(a)
    t = np.zeros_like(a)
    a0 = a <= eps
    e0 = e <= eps
    # both degenerate: s = t = 0
    m = a0 & ~e0                      # first is a point
    t[m] = np.clip(f[m] / e[m], 0, 1)
    m = ~a0 & e0                      # second is a point
    s[m] = np.clip(-c[m] / a[m], 0, 1)
    m = ~a0 & ~e0
    denom = a * e - b * b
    sm = np.zeros_like(a)
    par = m & (denom > eps)
    sm[par] = np.clip((b[par] * f[par] - c[par] * e[par]) / denom[par], 0, 1)
    tm = np.where(m, (b * sm + f) / np.where(e0, 1, e), 0)
    lo = m & (tm < 0)
    hi = m & (tm > 1)
    tm[lo] = 0
    sm[lo] = np.clip(-c[lo] / a[lo], 0, 1)
    tm[hi] = 1
    sm[hi] = np.clip((b[hi] - c[hi]) / a[hi], 0, 1)
    s[m] = sm[m]
    t[m] = tm[m]
    c1 = p1 + s[:, None] * d1
    c2 = p2 + t[:, None] * d2
    return np.linalg.norm(c1 - c2, axis=1)


# --------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------

def ceil_to(x, step):
    return math.ceil(x / step - 1e-9) * step


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("urdf")
    ap.add_argument("meshdir")
    ap.add_argument("--base", help="base link (default: the URDF's root link)")
    ap.add_argument("--tip", help="tip link (default: end of the unbranched chain)")
    ap.add_argument("--tool", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                    metavar=("X", "Y", "Z"),
                    help="end point e in the tip link's frame (the scenario's "
                         "arm.tool_offset); default 0 0 0 = the tip link's origin")
    ap.add_argument("--radii", type=float, nargs="+", metavar="R",
                    help="radii (one per capsule, c_0 first) to use in the pair "
                         "analysis instead of the computed, rounded ones")
    ap.add_argument("--samples", type=int, default=20000,
                    help="random poses within the joint limits for the pair analysis")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--round-mm", type=float, default=5.0)
    args = ap.parse_args()

    name, links, joints = load_urdf(args.urdf)
    base, tip = default_base_tip(links, joints)
    base = args.base or base
    tip = args.tip or tip
    chain = chain_between(joints, base, tip)
    notes = []
    for j in chain:
        if j.type == "prismatic" or j.type not in ("revolute", "continuous", "fixed"):
            raise SystemExit(f"joint {j.name} is {j.type}; only revolute/continuous/fixed handled")
        if j.type == "continuous":
            notes.append(f"{j.name} is continuous: sampled over [-pi, pi]")
        if j.type != "fixed" and np.linalg.norm(np.asarray(j.axis) - [0, 0, 1]) > 1e-9:
            notes.append(f"{j.name} axis is {j.axis}, not z")
    for j in joints:
        if j not in chain and j.type not in ("fixed",):
            notes.append(f"joint {j.name} ({j.type}) is off the chain and ignored")

    # Fold fixed joints: movable[k-1] = (joint k, transform from frame k-1
    # to frame k at q = 0, fixed joints before joint k included); frame 0 is
    # the base link, frame k the child link of movable joint k.
    movable = []
    acc = np.eye(4)
    for j in chain:
        if j.type == "fixed":
            acc = acc @ j.origin
            continue
        movable.append((j, acc @ j.origin))
        acc = np.eye(4)
    tip_offset = acc
    n = len(movable)
    frame_links = [base] + [j.child for j, _ in movable]

    # Geometry belonging to each frame: the frame's link and every link fixed
    # to it (through fixed joints only; movable joints start the next frame).
    groups = [fixed_descendants(lname, joints) for lname in frame_links]

    # Segment end (in frame idx) for each capsule.
    tool = np.asarray(args.tool, float)
    e_local = tip_offset[:3, :3] @ tool + tip_offset[:3, 3]     # e in frame n
    seg_end = [movable[i][1][:3, 3] for i in range(n)] + [e_local]
    step = args.round_mm / 1000.0

    rows = []
    radii = []
    group_pts = []          # per frame: list of (points in that frame, pad)
    for idx in range(n + 1):
        a = np.zeros(3)
        b = seg_end[idx]
        best = 0.0
        files = []
        nverts = 0
        group_pts.append([])
        for lname, tf in groups[idx]:
            for col in links.get(lname, []):
                t = tf @ col.origin
                if col.kind == "mesh":
                    path = resolve_mesh(col.filename, args.meshdir)
                    v = read_mesh(path) * np.asarray(col.scale)
                    pad = 0.0
                    files.append(os.path.relpath(path, args.meshdir))
                elif col.kind is None:
                    continue
                else:
                    v, pad = primitive_points(col)
                    files.append(f"<{col.kind}> of {lname}")
                w = v @ t[:3, :3].T + t[:3, 3]
                nverts += len(w)
                group_pts[-1].append((w, pad))
                best = max(best, float(point_segment_dist(w, a, b).max()) + pad)
        radii.append(ceil_to(best, step) if nverts else 0.0)
        rows.append((idx, frame_links[idx], float(np.linalg.norm(b)), best, radii[-1],
                     ", ".join(files) if files else "(no collision geometry)", nverts))

    print(f"# {name}: {args.urdf}\n")
    print(f"chain {base} -> {tip}: {n} movable joints "
          f"({', '.join(j.name for j, _ in movable)}); "
          f"e = tool point {' '.join(f'{v:g}' for v in tool)} in {tip}'s frame\n")
    print(f"| capsule | link | segment length (m) | covering radius (m) | "
          f"radius, rounded up to {args.round_mm:g} mm (m) | mesh file | vertices |")
    print("|---|---|---|---|---|---|---|")
    for idx, lname, length, r, rr, files, nv in rows:
        print(f"| c_{idx} | {lname} | {length:.4f} | {r:.4f} | {rr:.3f} | {files} | {nv} |")

    # Diagnostic: could the previous capsule carry link i's geometry? Link i
    # turns about joint i's axis relative to frame i-1, so the radius c_{i-1}
    # needs is the largest vertex distance over joint i's range. Sampled at
    # 0.25 deg steps; a vertex at distance rho from the axis moves at most
    # rho * step/2 between samples, which is added (conservative).
    print("\n## Diagnostic: radius c_{i-1} would need to cover link i's geometry too "
          "(link i swept over joint i's limits)\n")
    print("| link i | swept by joint | radius of c_{i-1} needed (m) | c_{i-1}'s own radius (m) "
          "| c_i's radius (m) |")
    print("|---|---|---|---|---|")
    for i in range(1, n + 1):
        j, off = movable[i - 1]
        if not group_pts[i]:
            continue
        lo, hi = ((-np.pi, np.pi) if j.type == "continuous" else (j.lower, j.upper))
        m = max(2, int(math.ceil(math.degrees(hi - lo) / 0.25)) + 1)
        th = np.linspace(lo, hi, m)
        half = (hi - lo) / (m - 1) / 2
        R = axis_angle_batch(j.axis, th)
        k = np.asarray(j.axis, float) / np.linalg.norm(j.axis)
        need = 0.0
        for w, pad in group_pts[i]:
            rho = np.linalg.norm(w - np.outer(w @ k, k), axis=1).max()
            for Rk in R:
                u = (w @ Rk.T) @ off[:3, :3].T + off[:3, 3]
                need = max(need, float(point_segment_dist(u, np.zeros(3), seg_end[i - 1]).max())
                           + pad + rho * half)
        print(f"| {frame_links[i]} | {j.name} | {need:.4f} | {rows[i - 1][3]:.4f} | "
              f"{rows[i][3]:.4f} |")

    print("\n## Joint limits (from the URDF)\n")
    print("| joint | type | axis | origin xyz | origin rpy | lower (deg) | upper (deg) |")
    print("|---|---|---|---|---|---|---|")
    for j in chain:
        if j.type == "fixed":
            lo = hi = "-"
        elif j.type == "continuous":
            lo, hi = "-180.0 (cont.)", "180.0 (cont.)"
        else:
            lo, hi = f"{math.degrees(j.lower):.1f}", f"{math.degrees(j.upper):.1f}"
        print(f"| {j.name} | {j.type} | {' '.join(f'{v:g}' for v in j.axis) if j.type != 'fixed' else '-'} "
              f"| {' '.join(f'{v:g}' for v in j.xyz)} | {' '.join(f'{v:g}' for v in j.rpy)} "
              f"| {lo} | {hi} |")

    # Forward kinematics, batched. Row 0 = zero configuration.
    rng = np.random.default_rng(args.seed)
    lows = []
    highs = []
    for j, _ in movable:
        if j.type == "continuous" or not (np.isfinite(j.lower) and np.isfinite(j.upper)):
            lows.append(-np.pi)
            highs.append(np.pi)
        else:
            lows.append(j.lower)
            highs.append(j.upper)
    lows = np.array(lows)
    highs = np.array(highs)
    q = np.vstack([np.zeros(n), rng.uniform(lows, highs, size=(args.samples, n))])
    N = len(q)
    T = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
    pts = [T[:, :3, 3].copy()]                          # p_0
    frames = [T.copy()]
    for i, (j, off) in enumerate(movable):
        R = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
        R[:, :3, :3] = axis_angle_batch(j.axis, q[:, i])
        T = T @ off @ R
        frames.append(T.copy())
        pts.append(T[:, :3, 3].copy())                   # p_{i+1}
    E = T @ tip_offset
    pts.append(E[:, :3, :3] @ tool + E[:, :3, 3])        # e
    P = np.stack(pts, 1)                                 # (N, n+2, 3)

    zero_inside = bool(np.all((lows <= 0) & (0 <= highs)))
    print("\n## Zero configuration (all joints 0) world points (m)\n")
    if not zero_inside:
        bad = [movable[i][0].name for i in range(n) if not (lows[i] <= 0 <= highs[i])]
        print(f"note: q = 0 is outside the limits of {', '.join(bad)}\n")
    print("| point | x | y | z | |p| |")
    print("|---|---|---|---|---|")
    labels = [f"p_{i}" for i in range(n + 1)] + ["e"]
    for i, lab in enumerate(labels):
        x, y, z = P[0, i]
        print(f"| {lab} | {x:.4f} | {y:.4f} | {z:.4f} | {np.linalg.norm(P[0, i]):.4f} |")

    lengths = np.array([r[2] for r in rows])
    samp_reach = np.linalg.norm(P[1:, -1], axis=1).max() if N > 1 else float("nan")
    print("\n## Reach\n")
    print(f"- upper bound max|e| <= sum of segment lengths c_0..c_{n} = {lengths.sum():.4f} m")
    print(f"- from the first joint (shoulder) p_1: sum c_1..c_{n} = {lengths[1:].sum():.4f} m")
    print(f"- largest |e| over {N - 1} random poses within limits: {samp_reach:.4f} m")
    print(f"- |e| at zero configuration: {np.linalg.norm(P[0, -1]):.4f} m")

    # Pair analysis (capsule k = segment P[:, k] -> P[:, k+1]).
    if args.radii:
        if len(args.radii) != n + 1:
            raise SystemExit(f"--radii needs {n + 1} values (c_0..c_{n})")
        radii = list(args.radii)
        which = "radii from --radii: " + " ".join(f"{r:g}" for r in radii)
    else:
        which = "radii rounded as in the table"
    print(f"\n## Non-adjacent capsule pairs ({which}; {N - 1} random poses + q=0)\n")
    print("Adjacent capsules c_i, c_{i+1} share the point p_{i+1} and always touch. "
          "For c_i, c_j (j >= i+2): in every pose dist <= L (the summed lengths of the "
          "capsules between them); L < r_i + r_j proves they always overlap.\n")
    print("| pair | between | L (m) | r_i + r_j (m) | always (proof) | min dist (m) | "
          "max dist (m) | sampled |")
    print("|---|---|---|---|---|---|---|---|")
    candidates = []
    for i in range(n + 1):
        for jdx in range(i + 2, n + 1):
            L = lengths[i + 1:jdx].sum()
            rs = radii[i] + radii[jdx]
            d = segment_segment_dist(P[:, i], P[:, i + 1], P[:, jdx], P[:, jdx + 1])
            proof = L < rs
            touch = d < rs
            sampled = ("all" if touch.all() else "some" if touch.any() else "none")
            if jdx == i + 2 or proof or sampled == "all":
                print(f"| c_{i}-c_{jdx} | {frame_links[i]} / {frame_links[jdx]} | {L:.4f} | "
                      f"{rs:.3f} | {'yes' if proof else 'no'} | {d.min():.4f} | "
                      f"{d.max():.4f} | {sampled} |")
            if proof or sampled == "all":
                candidates.append((i, jdx, proof))
    print("\nallowed_contacts candidates (always touching):",
          ", ".join(f"(c_{i}, c_{j}){'' if p else ' [sampled only]'}"
                    for i, j, p in candidates) or "none")
    print("(pairs listed with j > i+2 only when they always touch)")

    rpy_joints = [j.name for j in chain if any(abs(v) > 1e-12 for v in j.rpy)]
    if rpy_joints:
        notes.append("non-zero rpy in the origins of " + ", ".join(rpy_joints))
    zero_len = [f"c_{r[0]}" for r in rows if r[2] < 1e-9]
    if zero_len:
        notes.append("zero-length segments (spheres): " + ", ".join(zero_len))
    if notes:
        print("\n## Notes\n")
        for s in notes:
            print(f"- {s}")


if __name__ == "__main__":
    main()
