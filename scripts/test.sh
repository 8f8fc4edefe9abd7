#!/usr/bin/env bash
# The one test command: builds everything and runs every test of the workspace.
# It installs what it needs itself, so it works on a fresh clone.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --workspace --bins
cargo test --workspace --all-targets
