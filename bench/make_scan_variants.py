#!/usr/bin/python3
"""Makes "scans we have not seen" from the shared disk meshes, for bench/unseen_scans.sh.

Real scans differ from our test meshes in ways the pipeline must survive: a different crop
(jagged or round boundary, another part of the surface), sensor noise, other units and a far
origin, anisotropic scale, very coarse sampling. Each variant keeps disk topology by
construction (crops grow a face region one triangle at a time and only add a triangle whose
contact with the region is one edge plus a new vertex, or two edges), so every variant should
be meshed; anything else is a bug to look at.

usage: make_scan_variants.py OUT_DIR MESH...        (Debian's python3 with numpy)
"""
import gzip
import heapq
import os
import sys

import numpy as np


def read_obj(path):
    opener = gzip.open if path.endswith(".gz") else open
    verts, faces = [], []
    with opener(path, "rt") as f:
        for line in f:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                faces.append([int(tok.split("/")[0]) - 1 for tok in line.split()[1:4]])
    return np.array(verts), np.array(faces, dtype=np.int64)


def write_obj(path, verts, faces):
    with open(path, "w") as f:
        f.write("# otquad scan variant (bench/make_scan_variants.py)\n")
        for v in verts:
            f.write("v %.17g %.17g %.17g\n" % tuple(v))
        for t in faces:
            f.write("f %d %d %d\n" % (t[0] + 1, t[1] + 1, t[2] + 1))


def face_neighbours(faces):
    edge_faces = {}
    for fi, t in enumerate(faces):
        for k in range(3):
            a, b = t[k], t[(k + 1) % 3]
            edge_faces.setdefault((min(a, b), max(a, b)), []).append(fi)
    return edge_faces


def grow_disk(verts, faces, seed_face, target_faces, priority):
    """Grows a face region from seed_face in priority order, keeping it a topological disk."""
    edge_faces = face_neighbours(faces)
    in_region = np.zeros(len(faces), dtype=bool)
    vertex_uses = np.zeros(len(verts), dtype=np.int64)
    region_edges = {}  # edge -> number of region faces on it

    def edges_of(fi):
        t = faces[fi]
        return [(min(t[k], t[(k + 1) % 3]), max(t[k], t[(k + 1) % 3])) for k in range(3)]

    def addable(fi):
        shared = [e for e in edges_of(fi) if region_edges.get(e, 0) == 1]
        t = faces[fi]
        if len(shared) == 1:
            a, b = shared[0]
            third = [v for v in t if v != a and v != b][0]
            return vertex_uses[third] == 0
        return len(shared) == 2

    def add(fi):
        in_region[fi] = True
        for v in faces[fi]:
            vertex_uses[v] += 1
        for e in edges_of(fi):
            region_edges[e] = region_edges.get(e, 0) + 1

    add(seed_face)
    heap = []
    count = 1

    def push_neighbours(fi):
        for e in edges_of(fi):
            for g in edge_faces[e]:
                if not in_region[g]:
                    heapq.heappush(heap, (priority(g), g))

    push_neighbours(seed_face)
    while heap and count < target_faces:
        _, fi = heapq.heappop(heap)
        if in_region[fi] or not addable(fi):
            continue
        add(fi)
        count += 1
        push_neighbours(fi)
    kept = faces[in_region]
    used = np.unique(kept)
    remap = -np.ones(len(verts), dtype=np.int64)
    remap[used] = np.arange(len(used))
    return verts[used], remap[kept]


def mean_edge(verts, faces):
    e = verts[faces[:, 1]] - verts[faces[:, 0]]
    return float(np.mean(np.linalg.norm(e, axis=1)))


def variants(name, verts, faces, rng):
    centroids = verts[faces].mean(axis=1)
    centre = verts.mean(axis=0)
    # A crop centred away from the mesh centre: another part of the surface, boundary cut through it.
    offset_seed = int(np.argmin(np.linalg.norm(centroids - (centre + 0.25 * (verts.max(0) - verts.min(0))), axis=1)))
    middle_seed = int(np.argmin(np.linalg.norm(centroids - centre, axis=1)))
    dist = np.linalg.norm(centroids - centroids[offset_seed], axis=1)
    yield "crop_round", grow_disk(verts, faces, offset_seed, len(faces) // 2, lambda g: dist[g])
    noise = rng.random(len(faces))
    dmid = np.linalg.norm(centroids - centroids[middle_seed], axis=1)
    scale = dmid.max()
    # Ragged: distance plus a random term, like a scanner's ragged silhouette (100-200 boundary
    # vertices with one triangle on a 13k-vertex crop); jagged: a strong random term, a boundary
    # with narrow peninsulas everywhere (a stress case more than a scan).
    yield "crop_ragged", grow_disk(verts, faces, middle_seed, int(len(faces) * 0.6),
                                   lambda g: dmid[g] / scale + 0.05 * noise[g])
    yield "crop_jagged", grow_disk(verts, faces, middle_seed, int(len(faces) * 0.6),
                                   lambda g: dmid[g] / scale + 0.35 * noise[g])
    h = mean_edge(verts, faces)
    yield "noisy", (verts + rng.normal(scale=0.25 * h, size=verts.shape), faces)
    yield "mm_far", (verts * 1e-3 + np.array([1.0e4, -2.0e4, 5.0e3]), faces)
    yield "stretched", (verts * np.array([8.0, 1.0, 1.0]), faces)
    small = grow_disk(verts, faces, middle_seed, 1500, lambda g: dmid[g])
    yield "tiny_1500f", small


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(7)
    for path in sys.argv[2:]:
        base = os.path.basename(path).split(".")[0]
        verts, faces = read_obj(path)
        for tag, (v, f) in variants(base, verts, faces, rng):
            target = os.path.join(out, "%s__%s.obj" % (base, tag))
            write_obj(target, v, f)
            print("%s: %d vertices, %d faces" % (target, len(v), len(f)))


if __name__ == "__main__":
    main()
