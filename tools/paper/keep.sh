#!/bin/bash
# Keeps a long study's finished tests in the repository, so that a study
# spread over several sessions (each on a fresh machine) loses none of them.
#
#   tools/paper/keep.sh save STUDYDIR KEEPDIR     copy each finished test's
#       small outputs (config, marker, summary, timeseries, specimen figures,
#       log and bulging.csv; no plots, VTK, checkpoint or packing)
#   tools/paper/keep.sh restore KEEPDIR STUDYDIR  put them back into a study
#       folder prepared by `triax study WHAT --out STUDYDIR --emit slurm`;
#       `triax study STUDYDIR` then skips them as finished (same config.toml)
set -euo pipefail
mode=$1 src=$2 dst=$3
files="config.toml triax-run.json summary.json timeseries.csv specimen.json grading.csv log.txt"
case $mode in
save)
    for d in "$src"/*/; do
        t=$(basename "$d")
        [ -f "$d/summary.json" ] && grep -q '"status": *"finished"' "$d/triax-run.json" 2>/dev/null || continue
        mkdir -p "$dst/$t/plots"
        for f in $files; do [ -f "$d/$f" ] && cp "$d/$f" "$dst/$t/$f"; done
        [ -f "$d/plots/bulging.csv" ] && cp "$d/plots/bulging.csv" "$dst/$t/plots/"
    done
    echo "kept $(ls "$dst" | wc -l) finished tests in $dst" ;;
restore)
    for d in "$src"/*/; do
        t=$(basename "$d")
        mkdir -p "$dst/$t"
        cp -r "$d"/. "$dst/$t/"
    done
    echo "restored $(ls "$src" | wc -l) finished tests into $dst" ;;
*) echo "usage: keep.sh save STUDYDIR KEEPDIR | restore KEEPDIR STUDYDIR" >&2; exit 2 ;;
esac
