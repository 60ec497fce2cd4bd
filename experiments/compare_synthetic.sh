#!/usr/bin/env bash
# Temporal models ranked by task cost on the built-in synthetic office (no data needed):
# every task, every model (HyT-KM's fits take several minutes each). Add --quick for the
# few-minute version the README runs; extra options are passed on.
set -euo pipefail
cd "$(dirname "$0")/.."
chronoenv compare --out "${OUT:-results/compare_synthetic}" "$@"
