#!/bin/sh
# Runs the libFuzzer targets for a bounded time (`run`) or minimises what they found into the
# committed corpus (`merge`). Called by `make fuzz` / `make fuzz-merge`; see docs/RELIABILITY.md.
set -u
mode=${1:-run}
[ $# -gt 0 ] && shift
FUZZ_B=${FUZZ_B:-build/fuzz}
FUZZ_SECONDS=${FUZZ_SECONDS:-90}

# Limits that hold for every input: at most 256 MB in one allocation and 1 GB resident, at
# most 10 s per input; an input past them is reported as a crash, like a sanitizer error.
limits="-rss_limit_mb=1024 -malloc_limit_mb=256 -timeout=10"

# theme_large is fuzz_theme again, on inputs up to the loader's 1 MiB cap, from generated
# seeds of many settings, long arrays and deep nesting: the costs that grow faster than the
# input (libconfig's linear member lookup made 50,000 settings take a minute). 5 s an input.
options() {   # per-target input size and dictionary
    case $1 in
        theme) echo "-max_len=4096 -dict=tests/fuzz/theme.dict" ;;
        theme_large) echo "-max_len=1048576 -len_control=0 -timeout=5 -dict=tests/fuzz/theme.dict" ;;
        cli) echo "-max_len=1024 -dict=tests/fuzz/cli.dict" ;;
    esac
}

large_seeds() {  # writes the large inputs into $1
    mkdir -p "$1"
    head='name = "large"; bottle = { height = 28.0; radius = [ 5.0 ]; };'
    awk -v h="$head" 'BEGIN { print h; for (i = 0; i < 4090; i++) print "k" i " = " i ";" }' \
        >"$1/settings-4090"
    awk -v h="$head" 'BEGIN { print h; for (i = 0; i < 60000; i++) print "k" i " = 1;" }' \
        >"$1/settings-60000"
    awk -v h="$head" 'BEGIN { print h; printf "g = {"; for (i = 0; i < 20000; i++)
        printf " k%d = %d;", i, i; print " };" }' >"$1/group-20000"
    awk -v h="$head" 'BEGIN { print h; printf "a = [ 0.5"; for (i = 0; i < 100000; i++)
        printf ", 0.5"; print " ];" }' >"$1/array-100000"
    awk -v h="$head" 'BEGIN { print h; for (i = 0; i < 32; i++) printf "g%d = { ", i;
        for (i = 0; i < 32; i++) printf "}; "; print "" }' >"$1/nested-32"
    awk -v h="$head" 'BEGIN { print h; for (i = 0; i < 15000; i++)
        print "# a comment line of some length to make up the bulk of the file" }' \
        >"$1/comments"
}

seeds() {     # read-only seed directories: the committed corpus, regressions, hand-written
    # ones and examples; only those that exist (git keeps no empty directory)
    if [ "$1" = theme_large ]; then
        large_seeds "$FUZZ_B/large-seeds"
        echo "$FUZZ_B/large-seeds"
        return
    fi
    dirs="tests/fuzz/corpus/$1 tests/fuzz/regressions/$1 tests/fuzz/seeds/$1"
    [ "$1" = theme ] && dirs="$dirs themes tests/data/themes"
    for dir in $dirs; do
        [ -d "$dir" ] && echo "$dir"
    done
}

summary() {   # figures from libFuzzer's log: executions, exec/s, coverage, corpus
    log=$1
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
    status=$(grep -E '^#[0-9]+' "$log" | grep ' cov: ' | tail -n 1)
    cov=$(echo "$status" | sed -n 's/.* cov: \([0-9]*\).*/\1/p')
    ft=$(echo "$status" | sed -n 's/.* ft: \([0-9]*\).*/\1/p')
    corp=$(echo "$status" | sed -n 's/.* corp: \([0-9]*\/[0-9a-zA-Z]*\).*/\1/p')
    printf '%s: %s executions, %s exec/s, cov %s, ft %s, corpus %s\n' "$2" "${execs:-?}" \
        "${rate:-?}" "${cov:-?}" "${ft:-?}" "${corp:-?}"
}

failed=""
for name in "$@"; do
    prog="$FUZZ_B/fuzz_${name%_large}"
    work="$FUZZ_B/corpus/$name"      # what this machine's runs found (not committed)
    artifacts="$FUZZ_B/artifacts/$name/"
    log="$FUZZ_B/logs/$name.log"
    mkdir -p "$work" "$artifacts" "$FUZZ_B/logs"
    # shellcheck disable=SC2046
    case $mode in
    run)
        echo "fuzz: $name for ${FUZZ_SECONDS}s (log: $log)"
        if "$prog" $limits $(options "$name") -max_total_time="$FUZZ_SECONDS" \
               -print_final_stats=1 -artifact_prefix="$artifacts" \
               "$work" $(seeds "$name") >"$log" 2>&1; then
            summary "$log" "$name"
        else
            summary "$log" "$name"
            tail -n 40 "$log" | sed 's/^/    | /'
            echo "fuzz: $name FAILED; the input is in $artifacts" >&2
            echo "fuzz: copy it to tests/fuzz/regressions/$name/ (make test replays it)" >&2
            failed="$failed $name"
        fi
        ;;
    merge)
        case $name in *_large) echo "fuzz-merge: $name: its seeds are generated, not kept"
                               continue ;; esac
        # The smallest set of inputs that covers every edge the committed corpus and this
        # machine's finds cover beyond what the seeds (always passed too) already reach:
        # the seeds go into the output first, as covered ground, and are taken out after.
        merged="$FUZZ_B/merged/$name"
        rm -rf "$merged"
        mkdir -p "$merged"
        for dir in $(seeds "$name"); do
            [ "$dir" = "tests/fuzz/corpus/$name" ] && continue
            for f in "$dir"/*; do
                [ -f "$f" ] && cp "$f" "$merged/seed-$(sha1sum "$f" | cut -d' ' -f1)"
            done
        done
        if ! "$prog" $limits $(options "$name") -use_counters=0 -set_cover_merge=1 \
                "$merged" "tests/fuzz/corpus/$name" "$work" >"$log" 2>&1; then
            tail -n 20 "$log"
            failed="$failed $name"
            continue
        fi
        rm -f "$merged"/seed-*
        mkdir -p "tests/fuzz/corpus/$name"
        rm -f "tests/fuzz/corpus/$name"/*
        cp "$merged"/* "tests/fuzz/corpus/$name/" 2>/dev/null
        echo "fuzz-merge: $name: $(ls "tests/fuzz/corpus/$name" | wc -l) files," \
             "$(cat "tests/fuzz/corpus/$name"/* 2>/dev/null | wc -c) bytes in" \
             "tests/fuzz/corpus/$name ($(tail -n 1 "$log"))"
        ;;
    *)
        echo "usage: $0 run|merge TARGET..." >&2
        exit 2
        ;;
    esac
done
if [ -n "$failed" ]; then
    echo "fuzz: failed:$failed" >&2
    exit 1
fi
