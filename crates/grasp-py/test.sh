#!/usr/bin/env bash
# Installs the Python bindings the way a user does (`pip install ./crates/grasp-py`: maturin
# builds the abi3 wheel from source) and runs their pytest suite, the Ray example's included
# (it compares a Ray run with sharded `grasp batch` runs, so the release `grasp` is built too).
# Needs python3 with pip and pytest; the Ray test needs `ray` (`pip install ray`) and skips
# without it unless DEXGRASP_REQUIRE_RAY=1.
set -euo pipefail
cd "$(dirname "$0")/../.."
python3 -m pip install --quiet --force-reinstall --no-deps ./crates/grasp-py
cargo build --release --quiet -p grasp-cli
GRASP_BIN="$PWD/target/release/grasp" python3 -m pytest -q crates/grasp-py/tests
