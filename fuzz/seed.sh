#!/usr/bin/env bash
# Seeds the fuzz corpora from ../shared (never committed: the models have their own
# licences). Run from the repository root: bash fuzz/seed.sh
set -euo pipefail
cd "$(dirname "$0")"
mkdir -p corpus/gltf_import corpus/js3d_import
cp ../../shared/gltf/*.gltf ../../shared/gltf/*.glb corpus/gltf_import/
cp ../../shared/scotty3d/*.js3d corpus/js3d_import/

# Hostile shapes the sample models lack, written small so the fuzzer can grow them:
# a node chain at the depth limit, many nodes instancing one mesh, an accessor of zeros
# with one sparse value, and a js3d transform chain.
python3 - <<'PY'
import base64, json, struct

def gltf(name, doc):
    with open(f"corpus/gltf_import/{name}.gltf", "w") as f:
        json.dump(doc, f)

tri = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
uri = "data:application/octet-stream;base64," + base64.b64encode(tri).decode()
buffers = {"buffers": [{"byteLength": 36, "uri": uri}],
           "bufferViews": [{"buffer": 0, "byteLength": 36}]}
position = {"componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}
mesh = [{"primitives": [{"attributes": {"POSITION": 0}}]}]

chain = [{"children": [i + 1]} for i in range(1023)] + [{"mesh": 0}]
gltf("seed_depth", {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": chain,
                    "meshes": mesh, "accessors": [dict(position, bufferView=0)], **buffers})

nodes = [{"mesh": 0, "translation": [i, 0, 0]} for i in range(256)]
gltf("seed_instances", {"asset": {"version": "2.0"}, "scenes": [{"nodes": list(range(256))}],
                        "nodes": nodes, "meshes": mesh,
                        "accessors": [dict(position, bufferView=0)], **buffers})

sparse = dict(position, count=60000, sparse={"count": 1,
              "indices": {"bufferView": 1, "componentType": 5125},
              "values": {"bufferView": 0}})
amp = dict(buffers)
amp["bufferViews"] = [{"buffer": 0, "byteLength": 12}, {"buffer": 0, "byteOffset": 12, "byteLength": 4}]
gltf("seed_amplification", {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}],
                            "nodes": [{"mesh": 0}], "meshes": mesh, "accessors": [sparse], **amp})

with open("../../shared/scotty3d/A4-particles.js3d") as f:
    scene = json.load(f)
transforms = scene["scene"]["transforms"]
for i in range(1024):
    transforms[f"chain{i}"] = {"parent": f"chain{i - 1}" if i else None,
                               "translation": [0, 0.01, 0], "rotation": [0, 0, 0, 1],
                               "scale": [1, 1, 1]}
with open("corpus/js3d_import/seed_depth.js3d", "w") as f:
    json.dump(scene, f)
PY
