# Sourced first by every shell test and by bench/desktop.sh: the program sees nothing of this
# machine's user or system setup, only the build tree (src/paths.c searches the tree when the
# program runs from it, and after the places below, so they must hold nothing):
#   HOME, XDG_CONFIG_HOME   user themes (lavalamp/themes) and the widget's widget.cfg
#   XDG_DATA_DIRS           system themes: unset, it means /usr/local/share:/usr/share, where
#                           an installed package's themes would win over the source tree's
#   XDG_DATA_HOME, XDG_RUNTIME_DIR   for the libraries (SDL, Mesa, xscreensaver)
#   LAVALAMP_BACKEND_PATH   unset: backends come from the build tree only
# (A `make install` into the build's own PREFIX is searched before the tree all the same: its
# directories are compiled in. A package for /usr is not.)
# They lie in a fresh directory under $BUILD/tests, removed at exit: set the EXIT trap with
# isolate_trap 'COMMANDS' (it runs COMMANDS, then removes it), never with trap directly.
# XDG_CACHE_HOME is $BUILD/tests/cache, kept between runs: Mesa's shader cache in it holds
# compiled shaders only, and a warm one saves most of memcheck's time.
BUILD=${BUILD:-build}
mkdir -p "$BUILD/tests/cache"
isolated=$(mktemp -d "$(cd "$BUILD/tests" && pwd)/env.XXXXXX") ||
    { echo "cannot make a private environment under $BUILD/tests"; exit 1; }
mkdir -p "$isolated/home" "$isolated/config" "$isolated/data" "$isolated/data-dirs" \
    "$isolated/runtime"
chmod 700 "$isolated/runtime"
export HOME="$isolated/home" XDG_CONFIG_HOME="$isolated/config" \
    XDG_DATA_HOME="$isolated/data" XDG_DATA_DIRS="$isolated/data-dirs" \
    XDG_RUNTIME_DIR="$isolated/runtime" XDG_CACHE_HOME="$(cd "$BUILD/tests/cache" && pwd)"
unset LAVALAMP_BACKEND_PATH
isolate_trap() {
    # shellcheck disable=SC2064
    trap "$1"'
rm -rf "$isolated"' EXIT
}
isolate_trap :
