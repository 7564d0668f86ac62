#!/usr/bin/env bash
# The HTML page of `gcz render --all` in a real headless browser (Debian's
# chromium): the page's script must draw the layer the address asks for
# (#layer=N): the DOM after loading has that layer's title and its walls,
# and screenshots of two layers differ. Usage: tests/render/browser.sh GCZ
# (the gcz binary). Each browser run is bounded by `timeout`.
set -euo pipefail
gcz=$(realpath "$1")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
browser() {
  timeout 90 chromium --headless --no-sandbox --disable-gpu --disable-quic \
    --no-first-run --disable-background-networking --disable-component-update \
    --disable-sync --user-data-dir="$work/profile" "$@" 2>/dev/null
}
"$gcz" plan --cells random:30 --layer-height 1 --no-gcode -o "$work/cube" >/dev/null
"$gcz" render "$work/cube" --all -o "$work/cube.html"
for n in 7 20; do
  browser --dump-dom "file://$work/cube.html#layer=$n" >"$work/dom$n.html"
  grep -q "<title>gcz render: cube: layer $n of 30, Z = $n.000 mm</title>" "$work/dom$n.html" || {
    echo "browser: #layer=$n did not set the title; the DOM has:" >&2
    grep -o '<title>[^<]*</title>' "$work/dom$n.html" >&2 || true
    exit 1
  }
  grep -q "data-layer=\"$n\"" "$work/dom$n.html" || { echo "browser: layer $n not drawn" >&2; exit 1; }
  walls=$(grep -o '<g id="walls"[^>]*>.*</g><g id="passes"' "$work/dom$n.html" | grep -o '<line' | wc -l)
  if [ "$walls" -lt 20 ]; then
    echo "browser: layer $n has $walls walls drawn" >&2
    exit 1
  fi
  echo "browser: #layer=$n: title and $walls walls drawn"
done
for n in 3 20; do
  browser --screenshot="$work/layer$n.png" --window-size=1100,900 "file://$work/cube.html#layer=$n" >/dev/null
  test -s "$work/layer$n.png"
done
if cmp -s "$work/layer3.png" "$work/layer20.png"; then
  echo "browser: the screenshots of layers 3 and 20 are the same picture" >&2
  exit 1
fi
echo "browser: screenshots of layers 3 and 20 differ ($(stat -c %s "$work/layer3.png") and $(stat -c %s "$work/layer20.png") bytes)"
