# A lamp nobody sees costs (almost) nothing, under a private Xvfb: unmapped, or fully covered
# by another window, the window draws no frames and runs no physics (--stats: a line per
# simulated second) and the process uses under 1% of a core (its CPU ticks in /proc); seen
# again it draws and simulates on from where it stopped, without a jump. And the frame budget:
# a budget no frame can meet coarsens the surface, then lowers the substeps.
. tests/lib/xtest.sh
tick=$(getconf CLK_TCK)
cpu_ticks() { awk '{ print $14 + $15 }' "/proc/$lamp/stat"; }
sim_seconds() { echo $(( $(wc -l <"$tmp/stats.csv") - 1 )); }
mapped() { xwininfo -name lavalamp 2>/dev/null | grep -q "IsViewable"; }
# busy_under SECONDS PERCENT: the lamp used under PERCENT% of a core over SECONDS, and ran
# no physics meanwhile.
busy_under() {
    c0=$(cpu_ticks); s0=$(sim_seconds)
    sleep "$1"
    used=$(( $(cpu_ticks) - c0 ))
    s1=$(sim_seconds)
    echo "$3: $used ticks of $(( $1 * tick )) in $1 s, simulated seconds $s0 -> $s1"
    [ $(( used * 100 )) -lt $(( $2 * $1 * tick )) ] || fail "$3: $used CPU ticks in $1 s"
    [ "$s1" -eq "$s0" ] || fail "$3: the physics ran ($s0 -> $s1 simulated seconds)"
}
# resumes: the lamp simulates again, at the wall clock's pace (no queued time caught up).
resumes() {
    s0=$(sim_seconds); t0=$(ms_now)
    poll 10 sh -c "[ \$(( \$(wc -l <'$tmp/stats.csv') - 1 )) -ge $(( s0 + 2 )) ]" ||
        fail "$1: it does not simulate again"
    wall=$(( ($(ms_now) - t0 + 999) / 1000 ))
    gained=$(( $(sim_seconds) - s0 ))
    [ "$gained" -le $(( wall + 1 )) ] || fail "$1: $gained simulated seconds in $wall s: a jump"
}

start_xvfb
"$lavalamp" --window --geometry 300x450+0+0 --stats "$tmp/stats.csv" 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
poll 20 mapped || fail "no lamp window"
win=$(xwininfo -name lavalamp | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p')
poll 10 sh -c "[ \$(wc -l <'$tmp/stats.csv') -ge 2 ]" || fail "the lamp does not simulate"

# Seen, it works (so the measure below can fail): well over 1% of a core.
c0=$(cpu_ticks)
sleep 2
seen=$(( $(cpu_ticks) - c0 ))
echo "seen: $seen ticks of $(( 2 * tick )) in 2 s"
[ $(( seen * 100 )) -ge $(( 5 * 2 * tick )) ] || fail "a shown lamp used only $seen ticks in 2 s"

"$xtool" unmap "$win" || fail "xtool unmap"
sleep 1
busy_under 10 1 "unmapped"
"$xtool" map "$win" || fail "xtool map"
resumes "mapped again"

# Fully covered by a screen-sized window: X's VisibilityNotify, not an SDL event.
"$xtool" create 1024x768 cover >"$tmp/cover" &
cover=$!; pids="$pids $cover"
poll 10 test -s "$tmp/cover" || fail "xtool create"
sleep 1
busy_under 5 1 "covered"
kill "$cover"; wait "$cover" 2>/dev/null
resumes "uncovered"
kill -TERM "$lamp"
pid_gone 5 "$lamp" || fail "still running 5 s after SIGTERM"
wait "$lamp" || fail "exit status $? after SIGTERM"

# A 1 ms budget (--rate 999: 1000 means no cap, and no budget) and costly physics (20x the
# time, 16 least substeps): the surface goes to its coarsest (level 1: cells 1.41x wider,
# short of facets), then the least substeps halve (16 -> 8 -> 4 -> 2 -> 1); never the amount
# of wax, and never a coarser surface.
"$lavalamp" --window --geometry 300x450 --rate 999 --frames 400 --fps --time-scale 20 \
    --set substeps=16 2>"$tmp/err" || fail "budget run"
grep -q "frame budget 1.0 ms: level 1, surface cells x1.41, least substeps 16" "$tmp/err" ||
    fail "no coarser surface at level 1"
grep -q "surface cells x1.41, least substeps [1248]\$" "$tmp/err" ||
    fail "the substeps were not lowered"
! grep -q "surface cells x[2-9]" "$tmp/err" || fail "the surface was coarsened past facets"
# A cell the user fixed is never widened, and --fps says so rather than quoting a scale.
"$lavalamp" --window --geometry 300x450 --rate 999 --frames 100 --fps --time-scale 20 \
    --set substeps=16 --set grid_cell=0.3 2>"$tmp/err" || fail "fixed-cell budget run"
grep -q "level 1, surface cells fixed at 0.3 cm, least substeps 16" "$tmp/err" ||
    fail "the budget did not report the fixed cell: $(grep "frame budget" "$tmp/err" | head -n 1)"
! grep -q "surface cells x" "$tmp/err" || fail "a fixed cell was reported as widened"
# As fast as possible (--rate 1000, as --delay 0 gives): no budget, full detail throughout.
"$lavalamp" --window --geometry 300x450 --rate 1000 --frames 200 --fps --set substeps=4 \
    2>"$tmp/err" || fail "uncapped run"
! grep -q "frame budget" "$tmp/err" || fail "an uncapped window changed its detail: $(grep "frame budget" "$tmp/err" | head -n 1)"
echo "hidden: ok"
