#!/usr/bin/env bash
# Install everything the test suite needs beyond Rust crates, so that `cargo test` runs every
# test (none passes without having checked something; a test whose tool is missing fails with
# this script's name). Idempotent: what is already there is left alone.
#   - Debian's chromium: the campaign report's headless-browser test
#   - the independent MCAP readers, pinned: Python (tests/readers/requirements.txt) and
#     TypeScript (tests/readers/package-lock.json)
#   - a single-node Slurm cluster on this machine (deploy/slurm/local-cluster.sh), when present
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

echo "== headless browser (Debian package chromium)"
if ! command -v chromium >/dev/null 2>&1; then
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends chromium
fi
chromium --version

echo "== independent MCAP readers (pinned)"
python3 -m pip install --quiet --disable-pip-version-check -r tests/readers/requirements.txt
(cd tests/readers && npm ci --no-audit --no-fund --silent)

if [ -f deploy/slurm/local-cluster.sh ]; then
    echo "== single-node Slurm cluster"
    $SUDO bash deploy/slurm/local-cluster.sh
fi
