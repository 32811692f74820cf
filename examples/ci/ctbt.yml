# ctbt as a CI gate over a directory of specs, with the findings shown by
# GitHub code scanning on the lines of the specs responsible.
#
# Copy to .github/workflows/ctbt.yml in a repository whose specs live in
# specs/ (see examples/ci/README.md). The job fails when any spec has an
# error-severity obligation refuted or unknown (exit 1) or cannot be read
# (exit 2); the SARIF is uploaded either way.
name: ctbt

on:
  push:
  pull_request:
  workflow_dispatch:

permissions:
  contents: read
  # upload-sarif writes code-scanning alerts.
  security-events: write

jobs:
  verify:
    runs-on: ubuntu-24.04
    steps:
      - uses: actions/checkout@v4

      # The z3 crate links the system libz3 (4.8.x on Ubuntu 22.04/24.04).
      - name: Install Z3
        run: sudo apt-get update && sudo apt-get install -y --no-install-recommends libz3-dev

      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2

      # Build ctbt. Here from the repository itself; elsewhere e.g.
      #   cargo install --locked --git <ctbt repository URL> ctbt
      - name: Build ctbt
        run: cargo build --release --locked && echo "$PWD/target/release" >> "$GITHUB_PATH"

      # The gate: exit 0 every error-severity obligation proved, 1 something
      # refuted or unknown, 2 bad input. Add --strict to fail on warnings
      # (Theorem 3) too, or --allow-unknown to let solver timeouts pass.
      - name: Verify the specs
        run: ctbt check specs/*.json --format sarif -o ctbt.sarif --timeout 30

      - name: Upload SARIF to code scanning
        if: always() && hashFiles('ctbt.sarif') != ''
        uses: github/codeql-action/upload-sarif@v3
        with:
          sarif_file: ctbt.sarif
          category: ctbt

      # Keep the SARIF as an artifact too (handy on forks, where pull
      # requests cannot write code-scanning alerts).
      - name: Keep the SARIF
        if: always() && hashFiles('ctbt.sarif') != ''
        uses: actions/upload-artifact@v4
        with:
          name: ctbt-sarif
          path: ctbt.sarif
