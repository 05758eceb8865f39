#!/usr/bin/env bash
# Re-fetch the vendored ECharts from the npm registry and check it is byte for byte the file in
# crates/flightbench-campaign/src/report/plot/ (or, with --update, replace it: then update ECHARTS_VERSION/ECHARTS_SHA256 in
# its mod.rs and README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
version=6.1.0
expected=b66b25aeb4df84e33199dc21694014d336d222cbd9deb0e5a7c14bd6aa0d0fd0
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && npm pack --silent "echarts@$version" >/dev/null && tar xzf "echarts-$version.tgz")
got=$(sha256sum "$work/package/dist/echarts.min.js" | cut -d' ' -f1)
if [[ "${1:-}" == "--update" ]]; then
    cp "$work/package/dist/echarts.min.js" "crates/flightbench-campaign/src/report/plot/echarts-$version.min.js"
    cp "$work/package/LICENSE" src/plot/ECHARTS-LICENSE
    cp "$work/package/NOTICE" src/plot/ECHARTS-NOTICE
    echo "copied echarts $version (sha256 $got)"
    exit 0
fi
if [[ "$got" != "$expected" ]]; then
    echo "error: npm's echarts@$version has sha256 $got, expected $expected" >&2
    exit 1
fi
cmp "$work/package/dist/echarts.min.js" "crates/flightbench-campaign/src/report/plot/echarts-$version.min.js"
echo "crates/flightbench-campaign/src/report/plot/echarts-$version.min.js is echarts@$version as published (sha256 $expected)"
