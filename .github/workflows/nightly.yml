# Nightly Monte Carlo campaign: runs the default campaign, compares it with the last
# successful night's result (the baseline artifact), publishes the verdict in the job summary
# and uploads the report. A regression fails the job (exit 1 of `campaign compare`).
name: nightly-campaign

on:
  schedule:
    - cron: "17 2 * * *"
  workflow_dispatch: {}

permissions:
  contents: read
  actions: read

jobs:
  campaign:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4

      - name: Toolchain
        run: rustup show && cargo --version

      - name: Build
        env:
          FLIGHTBENCH_GIT_REVISION: ${{ github.sha }}
        run: cargo build --release --locked

      - name: Run the default campaign
        run: ./target/release/flightbench campaign run --out campaign-out

      - name: Fetch the last baseline
        id: baseline
        continue-on-error: true
        uses: dawidd6/action-download-artifact@v6
        with:
          workflow: nightly.yml
          name: campaign-baseline
          path: baseline
          workflow_conclusion: success
          if_no_artifact_found: warn

      - name: Compare with the baseline
        run: |
          if [ -f baseline/manifest.json ]; then
            # The report's headline gets the verdict against the baseline (exit 1 = regression,
            # judged by the compare below; 2 = bad input, which stops here).
            rc=0
            ./target/release/flightbench campaign report campaign-out --baseline baseline || rc=$?
            [ "$rc" -le 1 ] || exit "$rc"
            ./target/release/flightbench campaign compare campaign-out --baseline baseline \
              --markdown-out verdict.md --json-out verdict.json
          else
            echo "No baseline yet: this run becomes the first baseline." | tee verdict.md
          fi

      - name: Job summary
        if: always()
        run: |
          [ -f verdict.md ] && cat verdict.md >> "$GITHUB_STEP_SUMMARY" || true

      - name: Upload the report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: campaign-report
          path: |
            campaign-out/
            verdict.md
            verdict.json
          if-no-files-found: warn

      # Only a night without regression becomes the next baseline.
      - name: Upload as the next baseline
        if: success()
        uses: actions/upload-artifact@v4
        with:
          name: campaign-baseline
          path: campaign-out/
          retention-days: 30
