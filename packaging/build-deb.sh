#!/bin/sh
# `make deb`: builds the Debian package with dpkg-buildpackage in a clean copy of the source
# tree (packaging/debian becomes its debian/), then unpacks it and checks that its program
# renders a frame using only the package's own themes, backends and video modules.
set -eu
version=${1:?usage: build-deb.sh VERSION}
out=build/deb
src="$out/lavalamp-$version"
rm -rf "$out"
mkdir -p "$src"
# The tree as committed or edited, without build outputs.
tar --exclude=./build --exclude=./.git -cf - . | (cd "$src" && tar -xf -)
rm -rf "$src/debian"
cp -R packaging/debian "$src/debian"
echo "deb: building in $src (log: $out/build.log)" >&2
if ! (cd "$src" && DEB_BUILD_OPTIONS="nocheck noddebs parallel=2" \
        dpkg-buildpackage -us -uc -b) >"$out/build.log" 2>&1; then
    tail -n 40 "$out/build.log" >&2
    echo "deb: dpkg-buildpackage failed (whole log: $out/build.log)" >&2
    exit 1
fi
deb=$(ls "$out"/lavalamp_"$version"_*.deb)
dpkg-deb -x "$deb" "$out/root"
# The unpacked tree stands in for /usr: the program finds its files under it.
env -u LAVALAMP_BACKEND_PATH XDG_CONFIG_HOME="$out/config" XDG_DATA_DIRS="$out/none" \
    "$out/root/usr/bin/lavalamp" --headless --size 120x180 --output "$out/smoke.png" >&2
for f in usr/libexec/xscreensaver/lavalamp usr/share/xscreensaver/config/lavalamp.xml \
         usr/share/applications/lavalamp.desktop usr/share/applications/screensavers/lavalamp.desktop \
         usr/share/man/man6/lavalamp.6.gz usr/lib/lavalamp/video/sdl.so; do
    [ -e "$out/root/$f" ] || { echo "deb: the package lacks /$f" >&2; exit 1; }
done
dpkg-deb --field "$deb" Package Version Architecture Depends >&2
echo "deb: $deb"
