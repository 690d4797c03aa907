#!/usr/bin/env bash
# Renders a study's report.html in headless Chromium (no network, no GPU)
# and writes a screenshot, to check that the page is self-contained and
# shows its tables and plots.
#
#   tools/check_report.sh STUDY_DIR/report.html [SCREENSHOT.png] [WIDTH,HEIGHT]
#
# Needs `chromium` (Debian/Ubuntu: apt-get install -y chromium). Exits
# non-zero when the page links anything outside itself or when Chromium
# writes no screenshot; then look at the PNG.
set -euo pipefail

report=${1:?usage: tools/check_report.sh REPORT.html [SCREENSHOT.png] [WIDTH,HEIGHT]}
shot=${2:-/tmp/report.png}
size=${3:-1200,2000}
[ -f "$report" ] || { echo "no such file: $report" >&2; exit 2; }

# Self-contained: every src/href is a data URI or an anchor in the page.
outside=$(grep -Eo '(src|href)="[^"]*"' "$report" | grep -Ev '^(src|href)="(data:|#)' || true)
if [ -n "$outside" ]; then
    echo "report links outside itself:" >&2
    echo "$outside" | head -5 >&2
    exit 1
fi

browser=$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)
[ -n "$browser" ] || { echo "chromium not found (apt-get install -y chromium)" >&2; exit 2; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
rm -f "$shot"
"$browser" --headless --no-sandbox --disable-gpu --disable-background-networking \
    --disable-component-update --disable-sync --no-first-run \
    --user-data-dir="$profile" --screenshot="$shot" --window-size="$size" \
    "file://$(realpath "$report")" >/dev/null 2>&1 || true
[ -s "$shot" ] || { echo "chromium wrote no screenshot" >&2; exit 1; }
echo "rendered $(grep -c '<img' "$report") inline plots; screenshot: $shot"
