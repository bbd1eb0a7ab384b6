# The real xscreensaver daemon under a private Xvfb, with `GL: <build>/lavalamp --root --fps`
# as its only program: on activation our process draws the lamp into the daemon's window
# (checked against a headless render of the same lamp), on deactivation it exits cleanly.
# Then a fresh account: --xscreensaver-add writes its list, and the daemon runs the lamp.
# The daemon refuses to run hacks as root, so as root the test runs it as the user
# lavalamp-test (created if absent) with a private HOME under /tmp.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
. tests/lib/xvfb.sh
. tests/lib/poll.sh
fail() { echo "FAIL: $*"; [ -n "${home:-}" ] && [ -f "$home/log" ] && tail -n 30 "$home/log" | sed 's/^/  log: /'; exit 1; }
for cmd in xscreensaver xscreensaver-command; do
    command -v $cmd >/dev/null 2>&1 || fail "$cmd is not installed (packaging/install-deps.sh installs xscreensaver)"
done
[ -x /usr/libexec/xscreensaver/xscreensaver-gl-visual ] ||
    fail "xscreensaver-gl is not installed (packaging/install-deps.sh installs it)"
lavalamp="$(cd "$(dirname "$BUILD/lavalamp")" && pwd)/lavalamp"
xtool="$BUILD/tests/support/xtool"
tmp=$(mktemp -d)
home=""
daemon=""
as_user() { "$@"; }
if [ "$(id -u)" -eq 0 ]; then
    user=lavalamp-test
    if ! id -u "$user" >/dev/null 2>&1; then
        # Another run may be creating it at the same moment: then it exists afterwards.
        useradd --system --no-create-home --home-dir /nonexistent --shell /usr/sbin/nologin \
            "$user" 2>/dev/null || id -u "$user" >/dev/null 2>&1 || fail "cannot create the user $user"
    fi
    as_user() { runuser -u "$user" -- "$@"; }
fi
home=$(mktemp -d /tmp/lavalamp-xss.XXXXXX)
stage=""
# The daemon's user gets private XDG directories of its own in it (ours are root's).
mkdir -p "$home/config" "$home/data" "$home/cache" "$home/runtime"
chmod 700 "$home/runtime"
[ "$(id -u)" -eq 0 ] && chown -R "$user" "$home"
cleanup() {
    [ -n "$daemon" ] && kill "$daemon" 2>/dev/null
    [ -n "${hack:-}" ] && kill -KILL "$hack" 2>/dev/null
    stop_xvfb
    wait 2>/dev/null
    rm -rf "$tmp" "$home" "$stage"
}
isolate_trap cleanup

# Sanitizer builds: the suppressions must be readable by the daemon's user too.
case ${LSAN_OPTIONS:-} in
    *suppressions=*)
        # (":suppressions=", so that print_suppressions=... is not taken for it)
        supp=$(echo ":$LSAN_OPTIONS" | sed 's/.*:suppressions=\([^:]*\).*/\1/')
        cp "$supp" "$home/lsan.supp" && chmod 644 "$home/lsan.supp" || fail "cannot copy $supp"
        LSAN_OPTIONS=$(echo ":$LSAN_OPTIONS" | sed "s|:suppressions=[^:]*|:suppressions=$home/lsan.supp|" | cut -c2-)
        ;;
esac
# The daemon's user must be able to run the build tree's program (theme, backends, video
# modules and all). A tree it cannot read (a clone under /root, say) is installed into a
# staging directory instead, and the installed hack is run from there.
probe() { as_user env ${LSAN_OPTIONS:+LSAN_OPTIONS=$LSAN_OPTIONS} "$1" --headless --size 32x48 --output "$home/probe.png"; }
if ! probe "$lavalamp" >"$tmp/probe" 2>&1; then
    stage=$(mktemp -d /tmp/lavalamp-xss-stage.XXXXXX)
    chmod 755 "$stage"
    make --no-print-directory -s SANITIZE="${SANITIZE:-}" BUILD="$BUILD" DESTDIR="$stage" install \
        >"$tmp/install" 2>&1 || { cat "$tmp/install"; fail "make install into $stage"; }
    echo "$lavalamp cannot be run by $(as_user id -un) ($(tail -n 1 "$tmp/probe")): using the installed hack"
    lavalamp="$stage/usr/local/libexec/xscreensaver/lavalamp"
    probe "$lavalamp" >"$tmp/probe" 2>&1 || { cat "$tmp/probe"; fail "$lavalamp cannot be run by $(as_user id -un)"; }
fi
cat >"$home/.xscreensaver" <<EOC
mode:		one
selected:	0
timeout:	0:30:00
cycle:		0:00:00
lock:		False
fade:		False
unfade:		False
splash:		False
dpmsEnabled:	False
grabDesktopImages:	False
chooseRandomImages:	False
programs:	GL: $lavalamp --root --fps	\n
EOC
[ "$(id -u)" -eq 0 ] && chown "$user" "$home/.xscreensaver"

"$lavalamp" --headless --size 1024x768 --output "$tmp/ref.png" >/dev/null || fail "reference frame"
start_xvfb
# The daemon hands its environment to the hack: sanitizer settings go along.
env_vars="HOME=$home DISPLAY=$DISPLAY PATH=$PATH XDG_CONFIG_HOME=$home/config"
env_vars="$env_vars XDG_DATA_HOME=$home/data XDG_CACHE_HOME=$home/cache XDG_RUNTIME_DIR=$home/runtime"
for v in ASAN_OPTIONS UBSAN_OPTIONS LSAN_OPTIONS; do
    eval "val=\${$v:-}"
    [ -n "$val" ] && env_vars="$env_vars $v=$val"
done
# shellcheck disable=SC2086
as_user env $env_vars xscreensaver --no-splash --verbose --log "$home/log" >"$tmp/daemon.out" 2>&1 &
daemon=$!
xss() { as_user env $env_vars xscreensaver-command "$@"; }
poll 15 xss -time || fail "the daemon did not start"

xss -activate >/dev/null || fail "xscreensaver-command -activate"
hack_started() {
    hack=$(sed -n 's/.*forked ".*lavalamp --root --fps" in pid \([0-9]*\).*/\1/p' "$home/log" | tail -n 1)
    [ -n "$hack" ]
}
poll 15 hack_started || fail "the daemon did not start lavalamp"
window=$(sed -n "s/.*in pid $hack on window \(0x[0-9a-f]*\).*/\1/p" "$home/log")
drawn() { "$xtool" snap root "$tmp/shot.png" && "$xtool" lamp "$tmp/shot.png" "$tmp/ref.png"; }
poll 30 drawn || { drawn; fail "no lamp on the screen"; }
echo "lavalamp (pid $hack) draws into the daemon's window $window"

xss -deactivate >/dev/null || fail "xscreensaver-command -deactivate"
# The daemon's gfx helper signals the hack when it gets round to it (4 s after deactivation
# on a loaded machine): time lavalamp's exit from the daemon's kill, not from the request.
poll 15 grep -q "killing pid $hack " "$home/log" || fail "the daemon did not stop lavalamp"
# It finishes the frame in flight first; under the sanitizers llvmpipe's first frames (its
# shaders compiled by LLVM, every allocation through ASan) can take seconds each.
limit=5
[ "${SANITIZE:-}" = 1 ] && limit=20
pid_gone $limit "$hack" || fail "lavalamp still runs $limit s after the daemon killed it"
# --fps prints its statistics after the main loop ends: a clean exit, not a killed process.
poll 5 grep -q "^lavalamp: frames [0-9]" "$home/log" || fail "lavalamp did not exit through its main loop"
grep -E "AddressSanitizer|LeakSanitizer|runtime error|X Error|XIO|lavalamp: (error|cannot)" "$home/log" &&
    fail "errors in the daemon's log"
grep "^lavalamp: frames" "$home/log"

# A fresh account: no ~/.xscreensaver, so the daemon's list is the defaults', which do not
# name lavalamp. `lavalamp --xscreensaver-add` writes the user's list with the lamp first;
# the daemon, restarted, then runs it as its first hack (xscreensaver-command -select 1).
xss -exit >/dev/null 2>&1
pid_gone 10 "$daemon" || kill "$daemon"
wait "$daemon" 2>/dev/null; daemon=""
rm -f "$home/.xscreensaver" "$home/log"
as_user env $env_vars "$lavalamp" --xscreensaver-add >"$tmp/add" 2>&1 ||
    { cat "$tmp/add"; fail "--xscreensaver-add"; }
grep -q "wrote $home/.xscreensaver with \"GL: $lavalamp --root\" first" "$tmp/add" ||
    { cat "$tmp/add"; fail "--xscreensaver-add said something else"; }
cp "$home/.xscreensaver" "$tmp/added"
as_user env $env_vars "$lavalamp" --xscreensaver-add >"$tmp/add" 2>&1 || fail "a second --xscreensaver-add"
grep -q "already lists lavalamp" "$tmp/add" && cmp -s "$home/.xscreensaver" "$tmp/added" ||
    { cat "$tmp/add"; fail "a second --xscreensaver-add changed the file"; }
# shellcheck disable=SC2086
as_user env $env_vars xscreensaver --no-splash --verbose --log "$home/log" >"$tmp/daemon.out" 2>&1 &
daemon=$!
poll 15 xss -time || fail "the daemon did not start with the written list"
xss -select 1 >/dev/null || fail "xscreensaver-command -select 1"
first_hack() {
    hack=$(sed -n 's/.*forked ".*lavalamp --root" in pid \([0-9]*\).*/\1/p' "$home/log" | tail -n 1)
    [ -n "$hack" ]
}
poll 15 first_hack || fail "the daemon's first hack is not lavalamp"
poll 30 drawn || { drawn; fail "no lamp on the screen from the written list"; }
xss -deactivate >/dev/null
echo "fresh account: --xscreensaver-add puts lavalamp first; the daemon runs it"
echo "xscreensaver: ok"
