#!/usr/bin/env bash
# Open an HTML file (e.g. a meshcat StaticHtml walk) in headless Chromium and save a screenshot.
#
#   scripts/check_html.sh WALK.html [OUT.png] [VIRTUAL_TIME_MS] [WIDTHxHEIGHT]
#
# VIRTUAL_TIME_MS (default 5000) is how much page time passes before the shot (the recorded
# animation autoplays, so this picks the moment shown). Exits non-zero if Chromium is missing,
# fails, or writes no screenshot. Needs Debian's chromium (apt-get install -y chromium).
set -euo pipefail
if [[ $# -lt 1 ]]; then
  echo "usage: $0 FILE.html [OUT.png] [VIRTUAL_TIME_MS] [WIDTHxHEIGHT]" >&2
  exit 2
fi
html=$(realpath "$1")
out=${2:-${html%.html}.png}
budget=${3:-5000}
size=${4:-1200x800}
[[ -f "$html" ]] || { echo "no such file: $html" >&2; exit 2; }
browser=$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)
[[ -n "$browser" ]] || { echo "chromium not found (apt-get install -y chromium)" >&2; exit 3; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
rm -f "$out"
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --user-data-dir="$profile" --screenshot="$(realpath -m "$out")" \
  --window-size="${size/x/,}" --virtual-time-budget="$budget" "file://$html" \
  >"$profile/chromium.log" 2>&1 || { rc=$?; cat "$profile/chromium.log" >&2; echo "chromium failed ($rc)" >&2; exit 1; }
[[ -s "$out" ]] || { cat "$profile/chromium.log" >&2; echo "no screenshot written" >&2; exit 1; }
echo "$out"
