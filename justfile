# Convenience recipes; every one is a plain command that also works without `just`.

# The whole test suite (sets up its peers first: the Python venv and the npm MCAP reader)
test:
    bash scripts/test.sh

# What CI runs: the suite, from a clean clone, without incremental compilation, then the fuzz smoke run (5 s a target) and clippy
ci:
    bash .ci/run

# The MOOSDB-compatible server on loopback
db *ARGS:
    cargo run --release -p moos-lite --bin moosdb-lite -- {{ARGS}}

fmt:
    cargo fmt --all

# Each fuzz target (moos-lite's four, iver2's, moos-share's, moos-live's two, dcf-moos's, moos-mcap's, auv-sim's) for FUZZ_SECONDS (default 10), built with cargo (no cargo-fuzz install)
fuzz-smoke *TARGETS:
    bash scripts/fuzz-smoke.sh {{TARGETS}}

# 60 s of moos-bench against moosdb-lite with a slow subscriber (RATE per publisher)
soak:
    bash scripts/soak-bench.sh
