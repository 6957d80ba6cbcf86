#!/usr/bin/python3
"""Writes generated seed inputs for the fuzz targets (fuzz/README.md).

    make-seeds.py TARGET OUTDIR [MESHDIR]

study: the built-in studies (study/data/*.json).
scene: the built-in scenes (scenes/data/*.json), with their ${MESHES} references as
       they are (the scene harness loads small in-memory meshes instead).
mesh:  small pieces of the shared meshes (MESHDIR, default ../shared/data/meshes):
       the first vertices of each OBJ/PLY and the faces that use only them, written
       as valid small files (ASCII and binary PLY kept as they are), each prefixed by
       the byte that makes the mesh harness name the file with the right extension.
Nothing here is committed: whole meshes stay in ../shared. Standard library only.
"""
import os
import pathlib
import shutil
import struct
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
# Index = first byte of a mesh input: must match kExtensions in fuzz/mesh_harness.cpp.
EXT = {".ply": 0, ".off": 1, ".obj": 2, ".stl": 3, ".gltf": 4}
KEEP = 40  # vertices per piece


def study_seeds(out):
    for f in sorted((ROOT / "study" / "data").glob("*.json")):
        shutil.copy(f, out / f.name)


def scene_seeds(out):
    for f in sorted((ROOT / "scenes" / "data").glob("*.json")):
        shutil.copy(f, out / f.name)


def obj_piece(path):
    verts, faces = [], []
    for line in path.read_text(errors="replace").splitlines():
        t = line.split()
        if not t:
            continue
        if t[0] == "v" and len(verts) < KEEP:
            verts.append(line)
        elif t[0] == "f":
            idx = []
            for tok in t[1:]:
                try:
                    idx.append(int(tok.split("/")[0]))
                except ValueError:
                    idx = []
                    break
            if idx and all(0 < i <= KEEP for i in idx):
                faces.append("f " + " ".join(str(i) for i in idx))
        if len(faces) >= 60:
            break
    if not faces:
        return None
    return ("\n".join(verts[:KEEP]) + "\n" + "\n".join(faces) + "\n").encode()


def ply_piece(path):
    data = path.read_bytes()
    end = data.find(b"end_header")
    if end < 0:
        return None
    end = data.index(b"\n", end) + 1
    header = data[:end].decode(errors="replace").splitlines()
    fmt = next(l.split()[1] for l in header if l.startswith("format"))
    elements, cur = [], None
    for l in header:
        t = l.split()
        if t and t[0] == "element":
            cur = [t[1], int(t[2]), []]
            elements.append(cur)
        elif t and t[0] == "property" and cur is not None:
            cur[2].append(t[1:])
    sizes = {"char": 1, "uchar": 1, "short": 2, "ushort": 2, "int": 4, "uint": 4, "float": 4, "double": 8,
             "int8": 1, "uint8": 1, "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float32": 4, "float64": 8}
    codes = {1: "b", 2: "h", 4: "i", 8: "d"}
    body, pos = data[end:], 0
    keep_v, out_elems = [], {}
    if fmt == "ascii":
        lines = body.decode(errors="replace").splitlines()
        li = 0
        for name, count, props in elements:
            rows = lines[li:li + count]
            li += count
            if name == "vertex":
                out_elems[name] = rows[:KEEP]
            elif name == "face":
                fs = [r for r in rows if r.split() and all(int(x) < KEEP for x in r.split()[1:])][:60]
                out_elems[name] = fs
            else:
                out_elems[name] = []
        text = []
        for l in header:
            t = l.split()
            if t and t[0] == "element":
                l = "element %s %d" % (t[1], len(out_elems.get(t[1], [])))
            text.append(l)
        blob = ("\n".join(text) + "\n").encode()
        for name, _, _ in elements:
            blob += "".join(r + "\n" for r in out_elems[name]).encode()
        return blob
    # binary little endian: fixed-size vertices, list faces
    le = "<" if fmt == "binary_little_endian" else ">"
    chunks = {}
    for name, count, props in elements:
        recs = []
        for _ in range(count):
            start = pos
            for p in props:
                if p[0] == "list":
                    n = struct.unpack_from(le + codes[sizes[p[1]]].upper() if sizes[p[1]] > 1 else le + "B", body, pos)[0]
                    pos += sizes[p[1]] + n * sizes[p[2]]
                else:
                    pos += sizes[p[0]]
            recs.append(body[start:pos])
            if name == "vertex" and len(recs) >= KEEP and count > KEEP:
                pos = start + (pos - start) * (count - len(recs) + 1)  # fixed size: skip the rest
                break
            if name == "face" and len(recs) >= 2000:
                break
        if name == "face":
            good = []
            for r in recs:
                n = r[0]
                idx = struct.unpack_from(le + "%di" % n, r, 1) if n else ()
                if all(0 <= i < KEEP for i in idx):
                    good.append(r)
            recs = good[:60]
        else:
            recs = recs[:KEEP]
        chunks[name] = recs
        if name != "vertex" and name != "face":
            break
    text = []
    for l in header:
        t = l.split()
        if t and t[0] == "element":
            l = "element %s %d" % (t[1], len(chunks.get(t[1], [])))
        text.append(l)
    blob = ("\n".join(text) + "\n").encode()
    for name, _, _ in elements:
        blob += b"".join(chunks.get(name, []))
    return blob


def mesh_seeds(out, meshdir):
    if not meshdir.is_dir():
        print("make-seeds: no shared meshes at %s; only the committed seeds are used" % meshdir, file=sys.stderr)
        return
    for f in sorted(meshdir.iterdir()):
        try:
            piece = obj_piece(f) if f.suffix == ".obj" else ply_piece(f) if f.suffix == ".ply" else None
        except (ValueError, IndexError, struct.error, StopIteration) as e:
            print("make-seeds: skipped %s (%s)" % (f.name, e), file=sys.stderr)
            continue
        if piece:
            (out / (f.stem + f.suffix + ".bin")).write_bytes(bytes([EXT[f.suffix]]) + piece)


def main():
    target, out = sys.argv[1], pathlib.Path(sys.argv[2])
    meshdir = pathlib.Path(sys.argv[3]) if len(sys.argv) > 3 else ROOT.parent / "shared" / "data" / "meshes"
    out.mkdir(parents=True, exist_ok=True)
    if target == "scene":
        scene_seeds(out)
    elif target == "mesh":
        mesh_seeds(out, meshdir)
    elif target == "study":
        study_seeds(out)
    n = len(list(out.iterdir()))
    print("make-seeds: %d generated seed(s) for %s in %s" % (n, target, out))


if __name__ == "__main__":
    main()
