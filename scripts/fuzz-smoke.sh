#!/usr/bin/env bash
# Runs each fuzz target (crates/moos-lite/fuzz, crates/iver2/fuzz, crates/moos-share/fuzz,
# crates/moos-live/fuzz, crates/dcf-moos/fuzz, crates/moos-mcap/fuzz and crates/auv-sim/fuzz,
# cargo-fuzz's layout) for a few seconds
# (FUZZ_SECONDS, default 10), one process and one thread each, starting from the committed
# seeds: moos-lite's are built from the wire vectors (scripts/fuzz-corpus.py), for parse_mission
# are this repository's mission files and two written by hand, and for parse_pattern (MOOS-IvP's
# seglist and polygon strings) are the specs of shared/dive/seglist-vectors.jsonl and edge cases
# written by hand; iver2's are
# sentences written by hand, moos-share's are the C++ pShare's datagrams and damaged copies,
# moos-live's are viewers' posts and requests written by hand, dcf-moos's are contact strings and
# obstacle files written by hand, moos-mcap's are pLogger files (the head of one by the C++ pLogger,
# others by hand, one found by fuzzing), auv-sim's are ESRI ASCII grids written by hand. CI runs it after the tests with FUZZ_SECONDS=5 (.ci/run), so
# a change to a codec or a parser never lands unfuzzed.
#
#   bash scripts/fuzz-smoke.sh                                  # every target, 10 s each
#   FUZZ_SECONDS=180 FUZZ_RELEASE=1 bash scripts/fuzz-smoke.sh decode_packet
#   bash scripts/fuzz-smoke.sh parse_sentence                   # only iver2's target
#   bash scripts/fuzz-smoke.sh decode_datagram                  # only moos-share's target
#
# It needs only the stable toolchain and no cargo-fuzz install: it builds the targets with
# cargo and the instrumentation cargo-fuzz 0.13 passes for `cargo fuzz build -s none`
# (SanitizerCoverage for libFuzzer, `--cfg fuzzing`, no sanitizer: our crates forbid unsafe
# code), then runs the libFuzzer executables. Only the fuzz crates of the targets asked for are
# built. By default the build is a quick one (opt-level 1, debug assertions on); FUZZ_RELEASE=1
# builds as `cargo fuzz build -O` does (release, one codegen unit: slower to build, faster to
# run) for long runs. `RUSTC_BOOTSTRAP=1 cargo fuzz run <target>` from crates/moos-lite,
# crates/iver2 or crates/moos-share works too, where cargo-fuzz is installed.
#
# A crash leaves its input in crates/<crate>/fuzz/artifacts/<target>/ and fails the script.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${FUZZ_SECONDS:-10}"
all_targets=(decode_packet server_connection db_rules parse_mission parse_pattern parse_sentence decode_datagram parse_payload parse_request parse_contact parse_alog parse_asc)
# the crate whose fuzz/ directory holds a target
crate_of() {
    case "$1" in
        decode_packet | server_connection | db_rules | parse_mission | parse_pattern) echo moos-lite ;;
        parse_sentence) echo iver2 ;;
        decode_datagram) echo moos-share ;;
        parse_payload | parse_request) echo moos-live ;;
        parse_contact) echo dcf-moos ;;
        parse_alog) echo moos-mcap ;;
        parse_asc) echo auv-sim ;;
        *) return 1 ;;
    esac
}
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all_targets[@]}")
crates=()
for t in "${targets[@]}"; do
    c="$(crate_of "$t")" || { echo "unknown fuzz target $t (known: ${all_targets[*]})" >&2; exit 2; }
    [[ " ${crates[*]-} " == *" $c "* ]] || crates+=("$c")
done
triple="$(rustc -vV | sed -n 's/^host: //p')"
flags="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4"
flags+=" -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table"
flags+=" -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing"
flags+=" -Cllvm-args=-simplifycfg-branch-fold-threshold=0"
case "$triple" in *-linux-*) flags+=" -Cllvm-args=-sanitizer-coverage-stack-depth" ;; esac
if [ -n "${FUZZ_RELEASE:-}" ]; then
    profile=(--release --config 'profile.release.debug="line-tables-only"')
    flags+=" -Ccodegen-units=1"
    dir=release
else
    profile=(--config 'profile.dev.opt-level=1' --config 'profile.dev.debug=0')
    flags+=" -Cdebug-assertions"
    dir=debug
fi
# one target directory for every fuzz crate, apart from the normal build's (other RUSTFLAGS):
# the crates they share (moos-lite is in two of them) are built once
target_dir="$root/target/fuzz-smoke"
for c in "${crates[@]}"; do
    fuzz="$root/crates/$c/fuzz"
    echo "building the $c fuzz targets ($dir, $triple)"
    start=$(date +%s)
    RUSTFLAGS="$flags" cargo build --locked --manifest-path "$fuzz/Cargo.toml" --target "$triple" \
        --target-dir "$target_dir" "${profile[@]}" --bins -q
    echo "built in $(( $(date +%s) - start )) s"
done
for t in "${targets[@]}"; do
    c="$(crate_of "$t")"
    fuzz="$root/crates/$c/fuzz"
    cd "$fuzz"
    mkdir -p "corpus/$t" "artifacts/$t"
    echo "== $t: ${seconds}s"
    # the first folder collects what this run finds (not committed); the seeds are read only
    seeds=()
    [ -d "seeds/$t" ] && seeds=("seeds/$t")
    set +e
    "$target_dir/$triple/$dir/$t" "corpus/$t" "${seeds[@]}" -artifact_prefix="artifacts/$t/" \
        -max_total_time="$seconds" -max_len=65536 -print_final_stats=1 >"artifacts/$t.log" 2>&1
    rc=$?
    set -e
    grep -E "^#[0-9]+.*(INITED|DONE)|stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb)|ERROR|panicked|SUMMARY|Test unit" \
        "artifacts/$t.log" || true
    # libFuzzer exits non-zero on a crash; the artifacts are checked too so no failure is hidden
    if [ $rc -ne 0 ] || compgen -G "artifacts/$t/*" >/dev/null; then
        tail -n 30 "artifacts/$t.log" >&2
        echo "$t: fuzzing failed (exit $rc); inputs in crates/$c/fuzz/artifacts/$t/" >&2
        exit 1
    fi
done
