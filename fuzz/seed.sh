#!/usr/bin/env bash
# Seeds the fuzz corpora from ../shared (never committed: the models have their own
# licences). Run from the repository root: bash fuzz/seed.sh
set -euo pipefail
cd "$(dirname "$0")"
mkdir -p corpus/gltf_import corpus/js3d_import
cp ../../shared/gltf/*.gltf ../../shared/gltf/*.glb corpus/gltf_import/
cp ../../shared/scotty3d/*.js3d corpus/js3d_import/
