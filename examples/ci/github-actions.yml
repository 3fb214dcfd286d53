# Verify the shipped batch (batches/shipped.toml) in 4 shards, then merge the shards' JUnit
# files into the one file the unsharded run writes. Copy to .github/workflows/ to use it.
# Each shard job fails with the worst exit code of its entries (4 > 3 > 1 > 0); the merge job
# runs even then (if: always()) and exits with the worst code over all entries.
name: verify-batch

on:
  push:
  pull_request:

jobs:
  verify:
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false
      matrix:
        shard: [0, 1, 2, 3]
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2
      - name: Build workcell
        run: cargo build --release --locked
      - name: Verify shard ${{ matrix.shard }} of 4
        run: >
          ./target/release/workcell verify-batch batches/shipped.toml
          --shard ${{ matrix.shard }}/4
          --junit verify-shard-${{ matrix.shard }}.xml
          --json verify-shard-${{ matrix.shard }}.json
      - name: Upload the shard's results
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: verify-shard-${{ matrix.shard }}
          path: |
            verify-shard-${{ matrix.shard }}.xml
            verify-shard-${{ matrix.shard }}.json
          if-no-files-found: error

  merge:
    needs: verify
    if: always()
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2
      - name: Build workcell
        run: cargo build --release --locked
      - name: Download every shard's results
        uses: actions/download-artifact@v4
        with:
          pattern: verify-shard-*
          merge-multiple: true
          path: shards
      - name: Merge the JUnit files (refuses missing or overlapping shards)
        run: ./target/release/workcell merge-junit verify-batch.xml shards/verify-shard-*.xml
      - name: Upload the merged JUnit file
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: verify-batch-junit
          path: verify-batch.xml
