#!/bin/sh
# `make deb`: builds the Debian package with dpkg-buildpackage in a clean copy of the source
# tree (packaging/debian becomes its debian/), then unpacks it and checks that its program
# renders a frame using only the package's own themes, backends and video modules, that
# lintian finds nothing to say (errors, warnings, notes or pedantic hints), and that a second
# build in another directory gives the same bytes (no build path in the package: a
# reproducible build).
set -eu
version=${1:?usage: build-deb.sh VERSION}
out=build/deb

# build_in DIR: the package built from a fresh copy of the tree in DIR/lavalamp-VERSION.
build_in() {
    src="$1/lavalamp-$version"
    rm -rf "$1"
    mkdir -p "$src"
    # The tree as committed or edited, without build outputs.
    tar --exclude=./build --exclude=./.git -cf - . | (cd "$src" && tar -xf -)
    rm -rf "$src/debian"
    cp -R packaging/debian "$src/debian"
    echo "deb: building in $src (log: $1/build.log)" >&2
    if ! (cd "$src" && DEB_BUILD_OPTIONS="nocheck noddebs parallel=2" \
            dpkg-buildpackage -us -uc -b) >"$1/build.log" 2>&1; then
        tail -n 40 "$1/build.log" >&2
        echo "deb: dpkg-buildpackage failed (whole log: $1/build.log)" >&2
        exit 1
    fi
}

rm -rf "$out"
build_in "$out/first"
deb=$(ls "$out"/first/lavalamp_"$version"_*.deb)
dpkg-deb -x "$deb" "$out/root"
# The unpacked tree stands in for /usr: the program finds its files under it.
for gl in osmesa egl; do
    env -u LAVALAMP_BACKEND_PATH XDG_CONFIG_HOME="$out/config" XDG_DATA_DIRS="$out/none" \
        LAVALAMP_HEADLESS_GL=$gl "$out/root/usr/bin/lavalamp" --headless --size 120x180 \
        --output "$out/smoke-$gl.png" >&2
done
for f in usr/libexec/xscreensaver/lavalamp usr/share/xscreensaver/config/lavalamp.xml \
         usr/share/applications/lavalamp.desktop usr/share/applications/screensavers/lavalamp.desktop \
         usr/share/man/man6/lavalamp.6.gz usr/lib/lavalamp/video/sdl.so \
         usr/lib/lavalamp/video/egl.so \
         usr/share/icons/hicolor/48x48/apps/lavalamp.png \
         usr/share/metainfo/io.github.lavalamp.metainfo.xml usr/share/doc/lavalamp/copyright; do
    [ -e "$out/root/$f" ] || { echo "deb: the package lacks /$f" >&2; exit 1; }
done
[ -L "$out/root/usr/libexec/xscreensaver/lavalamp" ] ||
    { echo "deb: the hack is a second copy, not a link" >&2; exit 1; }
dpkg-deb --field "$deb" Package Version Architecture Depends >&2

# lintian's own verdict, notes included ("info" tags are hints, not problems).
lintian --fail-on error,warning --display-level ">=pedantic" "$deb" >"$out/lintian.log" 2>&1 ||
    { cat "$out/lintian.log" >&2; echo "deb: lintian found problems" >&2; exit 1; }
if grep -q '^[EWIP]:' "$out/lintian.log"; then
    grep '^[EWIP]:' "$out/lintian.log" >&2
    echo "deb: lintian has something to say (above)" >&2
    exit 1
fi
echo "deb: lintian clean" >&2

build_in "$out/second-build"
again=$(ls "$out"/second-build/lavalamp_"$version"_*.deb)
if ! cmp -s "$deb" "$again"; then
    echo "deb: two builds differ: $deb and $again" >&2
    exit 1
fi
echo "deb: two builds, in $out/first and $out/second-build, are the same bytes" >&2
echo "deb: $deb"
