#!/bin/bash
# Runs the `paper` preset's tests two at a time (one thread each) in the order
# that finishes cases 2 and 3 first (issue 18's minimum: three seeds per
# point), then case 4, case 1, the validation and the sensitivity studies.
# Finished tests are skipped, interrupted ones resumed from their checkpoint.
# Task 56 (case4 d_S = 4 mm, the configuration of case3 d_L = 12 mm seed 1)
# comes last: `--task` copies a configuration named twice from its first test
# once that has finished. Tasks 37-39 (case3 d_L = 4 mm) come just before it
# but are runs of their own: a 90/10 "mixture" of 4 with 4 mm samples 9969
# grains, not case2 4 mm's 9968, so it is another configuration.
#
#   tools/paper/drive.sh BIN STUDYDIR [LOGDIR]
#
# STUDYDIR is prepared first with `BIN study paper --out STUDYDIR --emit
# slurm`, and the tests kept in the repository are put back with
# `tools/paper/keep.sh restore docs/paper/deformability-run STUDYDIR`; after the
# last task `BIN study STUDYDIR` writes results.csv and the report, and
# `tools/paper/keep.sh save STUDYDIR docs/paper/deformability-run` keeps what
# finished (do that before a session ends).
set -euo pipefail
bin=$(realpath "$1") dir=$(realpath "$2") logs=${3:-$2/../logs}
mkdir -p "$logs"
order="22 23 24 40 41 42 43 44 45 46 47 48 49 50 51 25 26 27 28 29 30 31 32 33 34 35 36 52 53 54 55 13 14 15 16 17 18 19 20 21 10 11 12 0 1 2 3 4 5 6 7 8 9 37 38 39 56"
export bin dir logs
printf '%s\n' $order | xargs -P 2 -I{} sh -c \
    '"$bin" study "$dir" --task {} --threads 1 > "$logs/task{}.log" 2>&1; echo "$(date -u +%FT%T) task {} rc=$?" >> "$logs/done.txt"'
