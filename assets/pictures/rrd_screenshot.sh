#!/usr/bin/env bash
# rrd_screenshot.sh FILE.rrd OUT.png [WAIT_MS] [WIDTHxHEIGHT]
# A screenshot of a recording as a user sees it: the file opened in Rerun's web viewer
# (from rerun-sdk 0.36.3, the viewer the README installs) in headless Chromium with
# software WebGL, no GPU or display needed. Installs on first use, into
# ${GROAN_PICTURES_CACHE:-~/.cache/groan-pictures}: Debian's chromium, rerun-sdk (PyPI) and
# playwright-core (npm, needs node). WAIT_MS: how long the viewer gets to load and draw.
set -euo pipefail
usage="usage: rrd_screenshot.sh FILE.rrd OUT.png [WAIT_MS] [WIDTHxHEIGHT]"
rrd=$(readlink -f "${1:?$usage}")
out=$(readlink -f "$(dirname "${2:?$usage}")")/$(basename "$2")
wait_ms=${3:-60000}
size=${4:-1600x1000}
cache=${GROAN_PICTURES_CACHE:-$HOME/.cache/groan-pictures}
mkdir -p "$cache"

if ! command -v chromium >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium nodejs npm >/dev/null
fi
if [[ ! -x $cache/venv/bin/rerun ]]; then
  python3 -m venv "$cache/venv" && "$cache/venv/bin/pip" install -q rerun-sdk==0.36.3
  "$cache/venv/bin/rerun" analytics disable >/dev/null 2>&1 || true
fi
if [[ ! -d $cache/node_modules/playwright-core ]]; then
  (cd "$cache" && npm init -y >/dev/null 2>&1 && npm install -q playwright-core@1 >/dev/null 2>&1)
fi

# the viewer's own binary (the venv's `rerun` is a Python wrapper whose child outlives a kill)
viewer=$(ls "$cache"/venv/lib/python3*/site-packages/rerun_sdk/rerun_cli/rerun 2>/dev/null | head -1)
[[ -x $viewer ]] || viewer=$cache/venv/bin/rerun
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
web=$(port)
grpc=$(port)
"$viewer" --web-viewer --web-viewer-port "$web" --port "$grpc" "$rrd" >"$cache/viewer.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true' EXIT
for _ in $(seq 100); do curl -s -o /dev/null "http://127.0.0.1:$web" && break; sleep 0.2; done

cat >"$cache/shot.js" <<'JS'
const { chromium } = require('playwright-core');
(async () => {
  const [url, out, wait, size] = process.argv.slice(2);
  const [width, height] = size.split('x').map(Number);
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium', headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
           '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const page = await browser.newPage({ viewport: { width, height } });
  page.on('pageerror', e => console.log('viewer page error:', String(e).slice(0, 300)));
  await page.goto(url);
  await page.waitForTimeout(Number(wait));
  await page.screenshot({ path: out });
  await browser.close();
})();
JS
(cd "$cache" && node shot.js "http://127.0.0.1:$web/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A$grpc%2Fproxy" "$out" "$wait_ms" "$size")
echo "wrote $out"
