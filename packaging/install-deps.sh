#!/bin/sh
# Installs the Debian/Ubuntu packages lavalamp needs to build and test, but only those
# whose pkg-config module (or program) is missing, so a ready machine is left alone.
# Optional groups, only when asked: --fuzz (clang and libFuzzer, for `make fuzz`), --deb
# (debhelper, dpkg-dev and lintian, for `make deb`).
set -eu

# pkg-config module, command or file  ->  Debian package
needs="
pkg:sdl2:libsdl2-dev
pkg:glew:libglew-dev
pkg:libconfig:libconfig-dev
pkg:osmesa:libosmesa6-dev
pkg:egl:libegl-dev
pkg:box2d:libbox2d-dev
pkg:cmocka:libcmocka-dev
pkg:libpng:libpng-dev
cmd:pkg-config:pkg-config
cmd:cc:gcc
cmd:c++:g++
cmd:Xvfb:xvfb
cmd:xauth:xauth
pkg:x11:libx11-dev
pkg:xext:libxext-dev
pkg:xrandr:libxrandr-dev
cmd:xwininfo:x11-utils
cmd:xscreensaver-command:xscreensaver
file:/usr/libexec/xscreensaver/xscreensaver-gl-visual:xscreensaver-gl
cmd:xcompmgr:xcompmgr
cmd:openbox:openbox
cmd:xprop:x11-utils
cmd:valgrind:valgrind
cmd:appstreamcli:appstream
cmd:desktop-file-validate:desktop-file-utils
"
for group in "$@"; do
    case $group in
        --fuzz) needs="$needs cmd:clang:clang fuzzer:libFuzzer:libclang-rt-dev" ;;
        --deb) needs="$needs cmd:dpkg-buildpackage:dpkg-dev cmd:dh:debhelper cmd:lintian:lintian" ;;
        *) echo "install-deps: unknown option $group (known: --fuzz, --deb)" >&2; exit 2 ;;
    esac
done

missing=""
for entry in $needs; do
    kind=${entry%%:*}; rest=${entry#*:}
    what=${rest%%:*}; package=${rest#*:}
    case $kind in
        pkg) command -v pkg-config >/dev/null 2>&1 && pkg-config --exists "$what" && continue ;;
        cmd) command -v "$what" >/dev/null 2>&1 && continue ;;
        file) [ -e "$what" ] && continue ;;
        fuzzer) command -v clang >/dev/null 2>&1 &&
                [ -f "$(clang --print-runtime-dir)/libclang_rt.fuzzer-$(uname -m).a" ] && continue ;;
    esac
    missing="$missing $package"
done

[ -z "$missing" ] && exit 0

echo "install-deps: installing:$missing" >&2
if [ "$(id -u)" -eq 0 ]; then
    run=""
elif command -v sudo >/dev/null 2>&1; then
    run="sudo"
else
    echo "install-deps: these packages are missing:$missing" >&2
    echo "install-deps: run as root or install sudo, e.g.: su -c 'apt-get install$missing'" >&2
    exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-deps: no apt-get here; install the equivalents of:$missing" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$run apt-get update -qq
# shellcheck disable=SC2086
$run apt-get install -y -qq --no-install-recommends $missing
