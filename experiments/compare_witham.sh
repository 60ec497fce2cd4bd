#!/usr/bin/env bash
# Temporal models ranked by task cost on the recorded Witham Wharf navigation world, on the
# tasks its recorded edge attempts drive (nav, schedule; its people from activity_witham
# also run terminal and search: --tasks nav,terminal,search,schedule). Extra options are
# passed on, e.g. --models hist,fremen or --backend dask --scheduler tcp://host:8786.
set -euo pipefail
cd "$(dirname "$0")/.."
chronoenv compare --world witham --data "${CHRONOENV_DATA:-../shared/datasets}" \
    --tasks nav,schedule --seeds 5 --episodes 40 --out "${OUT:-results/compare_witham}" "$@"
