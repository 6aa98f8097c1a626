#!/usr/bin/env bash
# Builds the abi3 wheel of the Python bindings, installs it and runs their pytest suite.
# Needs python3 with numpy, maturin and pytest (`python3 -m pip install maturin pytest numpy`).
set -euo pipefail
cd "$(dirname "$0")/../.."
maturin build --release --quiet -m crates/grasp-py/Cargo.toml --out target/wheels
wheel=$(ls -t target/wheels/dexgrasp-*.whl | head -1)
python3 -m pip install --quiet --force-reinstall --no-deps "$wheel"
python3 -m pytest -q crates/grasp-py/tests
