#!/usr/bin/env bash
# Makes the Debian package of the vehicle's stack, out/iver2-dcf_<version>_<arch>.deb:
#   /usr/bin/                    the programs (the vehicle profile: release, linked as one unit)
#   /etc/iver2-dcf/              the vehicle's configuration (config/iver2/), kept on upgrade
#   /lib/systemd/system/iver2-dcf.service
#                                moos-launch on /etc/iver2-dcf/vehicle.moos at boot,
#                                Restart=on-failure, its output in the journal
#   /var/log/iver2-dcf/          the logs (pLogMCAP's log_dir)
#   /usr/share/doc/iver2-dcf/    the README and the docs
#
#   bash scripts/package-deb.sh                    # builds the programs (--profile vehicle), then the package
#   bash scripts/package-deb.sh --bin-dir DIR      # packages the executables already in DIR
#   bash scripts/package-deb.sh --out DIR          # writes the package to DIR (default out/)
#
# Then, on the vehicle computer (Debian):
#   sudo apt install ./iver2-dcf_<version>_<arch>.deb    # or: sudo dpkg -i ...
#   sudo moos-launch --check /etc/iver2-dcf/vehicle.moos
#   sudo systemctl start iver2-dcf; journalctl -u iver2-dcf -f
#
# It needs only cargo, strip (binutils, which the Rust toolchain links with) and dpkg-deb
# (Debian's own packaging tool, in every Debian and Ubuntu).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin_dir=""
out="$root/out"
while [ $# -gt 0 ]; do
    case "$1" in
        --bin-dir) bin_dir="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        -h | --help) sed -n '2,22p' "$0"; exit 0 ;;
        *) echo "package-deb.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
done
command -v dpkg-deb >/dev/null || { echo "package-deb.sh: dpkg-deb is missing (apt install dpkg)" >&2; exit 1; }
command -v strip >/dev/null || { echo "package-deb.sh: strip is missing (apt install binutils)" >&2; exit 1; }
# the programs of the vehicle and its dock bench (not the benchmarks, not the study tool)
bins=(moos-launch moosdb-lite moos-scope pGuideDCF pSafetyEnvelope iIver2 pLogMCAP moos-mcap
      pShareLite pFoxglove mission-report iver2-preflight uSimAUV iver2-frontseat)
if [ -z "$bin_dir" ]; then
    cd "$root"
    args=()
    for b in "${bins[@]}"; do args+=(--bin "$b"); done
    cargo build --profile vehicle --locked --workspace "${args[@]}"
    bin_dir="$root/target/vehicle"
fi
version="$(sed -n 's/^version = "\(.*\)"/\1/p' "$root/Cargo.toml" | head -1)"
arch="$(dpkg --print-architecture)"
stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
pkg="$stage/iver2-dcf"
mkdir -p "$pkg/DEBIAN" "$pkg/usr/bin" "$pkg/etc/iver2-dcf" "$pkg/lib/systemd/system" \
    "$pkg/var/log/iver2-dcf" "$pkg/usr/share/doc/iver2-dcf"
for b in "${bins[@]}"; do
    [ -x "$bin_dir/$b" ] || { echo "package-deb.sh: no $b in $bin_dir" >&2; exit 1; }
    install -m 0755 "$bin_dir/$b" "$pkg/usr/bin/$b"
    # the profile (as release) keeps line tables for profiling; the vehicle needs the symbols
    # (backtraces) but not the debug info, a tenth of the size
    strip --strip-debug "$pkg/usr/bin/$b"
done
# the vehicle's configuration, its logs where the package puts them
for f in "$root"/config/iver2/*.moos; do
    install -m 0644 "$f" "$pkg/etc/iver2-dcf/$(basename "$f")"
done
sed -i 's|^define: LOG_DIR .*|define: LOG_DIR             = /var/log/iver2-dcf|' "$pkg/etc/iver2-dcf/vehicle.moos"
grep -q '^define: LOG_DIR  *= /var/log/iver2-dcf$' "$pkg/etc/iver2-dcf/vehicle.moos" ||
    { echo "package-deb.sh: vehicle.moos has no LOG_DIR define to set" >&2; exit 1; }
install -m 0644 "$root/packaging/iver2-dcf.service" "$pkg/lib/systemd/system/iver2-dcf.service"
install -m 0644 "$root/README.md" "$pkg/usr/share/doc/iver2-dcf/README.md"
cp -r "$root/docs" "$pkg/usr/share/doc/iver2-dcf/docs"
(cd "$pkg" && find etc -type f | sed 's|^|/|' | sort) > "$pkg/DEBIAN/conffiles"
size_kb="$(du -sk "$pkg" | cut -f1)"
cat > "$pkg/DEBIAN/control" <<EOF
Package: iver2-dcf
Version: $version
Architecture: $arch
Maintainer: iver2-dcf maintainers <iver2-dcf@localhost>
Installed-Size: $size_kb
Depends: libc6
Section: science
Priority: optional
Description: Autonomy stack for the Iver 2 AUV on MOOS
 pGuideDCF (Decentralized Control Functions guidance), pSafetyEnvelope, iIver2 (the front
 seat's serial protocol), pLogMCAP, a MOOSDB and moos-launch, with the vehicle's
 configuration in /etc/iver2-dcf and a systemd service that runs the mission at boot.
EOF
cat > "$pkg/DEBIAN/postinst" <<'EOF'
#!/bin/sh
set -e
if [ "$1" = "configure" ]; then
    mkdir -p /var/log/iver2-dcf
    if [ -d /run/systemd/system ]; then
        systemctl daemon-reload || true
        systemctl enable iver2-dcf.service || true
    fi
fi
EOF
cat > "$pkg/DEBIAN/prerm" <<'EOF'
#!/bin/sh
set -e
if [ -d /run/systemd/system ] && [ "$1" = "remove" ]; then
    systemctl disable --now iver2-dcf.service || true
fi
EOF
cat > "$pkg/DEBIAN/postrm" <<'EOF'
#!/bin/sh
set -e
if [ -d /run/systemd/system ]; then
    systemctl daemon-reload || true
fi
EOF
chmod 0755 "$pkg/DEBIAN/postinst" "$pkg/DEBIAN/prerm" "$pkg/DEBIAN/postrm"
mkdir -p "$out"
deb="$out/iver2-dcf_${version}_${arch}.deb"
dpkg-deb --root-owner-group --build "$pkg" "$deb" >/dev/null
echo "package-deb.sh: $deb ($(du -h "$deb" | cut -f1), ${#bins[@]} programs)"
