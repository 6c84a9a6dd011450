#!/usr/bin/env bash
# Check a built bundle away from the checkout: bash packaging/smoke_test.sh [BUNDLE] [WHERE]
#
# Copies BUNDLE (default packaging/dist/toonrig) to WHERE (default a fresh temp folder), then
# with the copy: `toonrig --help`; `toonrig rig` on the bundle's own arm example;
# `toonrig export ... --inbetweens 4 --format gif`; `toonrig pose`; and opens the app
# offscreen (QT_QPA_PLATFORM=offscreen) for 15 s, failing on a traceback or an early exit.
# Prints the bundle size and the timings. Needs no Python: only the bundle.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
SRC="${1:-$HERE/dist/toonrig}"
WHERE="${2:-$(mktemp -d /tmp/toonrig-bundle-test.XXXXXX)}"
[[ -x "$SRC/toonrig" ]] || { echo "smoke_test.sh: no bundle at $SRC (run packaging/build.sh)" >&2; exit 1; }

rm -rf "$WHERE/toonrig"
mkdir -p "$WHERE"
cp -a "$SRC" "$WHERE/toonrig"
B="$WHERE/toonrig"
EX="$B/_internal/toonrig/resources/examples"
OUT="$WHERE/out"
mkdir -p "$OUT"
cd "$OUT"  # nowhere near the checkout
export TOONRIG_DEBUG=1

seconds() {  # run "$@" quietly, print its wall time
    local t0 t1
    t0=$(date +%s.%N)
    "$@" > "$OUT/last.log" 2>&1 || { cat "$OUT/last.log"; echo "FAILED: $*" >&2; exit 1; }
    t1=$(date +%s.%N)
    python3 -c "print(f'{$t1 - $t0:.2f} s')" 2>/dev/null || echo "$t0 -> $t1"
}

echo "bundle:   $B ($(du -sh "$B" | cut -f1))"
echo "--help:   $(seconds "$B/toonrig" --help)"
grep -q "usage: toonrig" "$OUT/last.log"
echo "rig:      $(seconds "$B/toonrig" rig "$EX/arm_ref.svg" "$EX/arm_def.svg" -o out.rig.json)"
test -s out.rig.json
echo "export:   $(seconds "$B/toonrig" export out.rig.json -o frames --inbetweens 4 --format gif)"
test -s frames/animation.gif
echo "pose:     $(seconds "$B/toonrig" pose out.rig.json --t 0.5 -o half.svg)"
grep -q "<svg" half.svg

# The app, offscreen: it must stay up (timeout's exit status 124) and print no traceback.
set +e
# Its own settings folder: the test neither reads nor changes the user's toonrig settings.
XDG_CONFIG_HOME="$WHERE/config" QT_QPA_PLATFORM=offscreen timeout 15 "$B/toonrig" > app.log 2>&1
status=$?
set -e
if [[ $status -ne 124 ]] || grep -q "Traceback" app.log; then
    cat app.log
    echo "FAILED: the app exited with status $status (124 = still running after 15 s)" >&2
    exit 1
fi
echo "app:      stayed up 15 s offscreen, no traceback"
echo "OK ($WHERE)"
