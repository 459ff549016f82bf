#!/usr/bin/env bash
# simavr built from Debian's source package, optimised, for the bridge and the virtual Mega.
#
#   tools/build_simavr.sh [BUILD_DIR]     (default: the repository's build/; called by tools/setup.sh)
#
# Fetches the source package of the installed simavr version with apt (a private apt state under
# BUILD_DIR/simavr/apt: a deb-src entry derived from the machine's own deb sources, its own lists; the
# machine's apt configuration is not changed), unpacks it with dpkg-source (Debian's patches applied, as
# in Debian's libsimavr; no patch of ours) and compiles only what the bridge links: simavr's sim/ core and
# the atmega2560 core, with -O3 and LTO (portable x86-64: no -march), into BUILD_DIR/simavr/libsimavr.a
# with its headers in BUILD_DIR/simavr/include. Does nothing when that library is up to date.
# Any failure prints one line and removes the library: the Makefiles then link Debian's libsimavr.
# Always exits 0 (the build goes on with Debian's library).
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
OUT=$BUILD/simavr
LIB=$OUT/libsimavr.a
STAMP=$OUT/libsimavr.stamp      # what the library was built from and how: rebuilt when it changes
DESC=$OUT/libsimavr.desc        # one line for the binaries' --version (tools/simavr.mk)
FAILED=$OUT/failed              # the last attempt's key and reason: not retried until the key changes
CC=${CC:-cc}
# -O3 and LTO: the bridge's calls into avr_run_one, the cycle timers and the IO handlers get inlined
SIMAVR_CFLAGS=${SIMAVR_CFLAGS:--O3 -flto=auto -fno-fat-lto-objects}

version=$(dpkg-query -W -f='${source:Version}' simavr 2>/dev/null)
want="simavr $version; $CC $($CC -dumpfullversion 2>/dev/null); $SIMAVR_CFLAGS; $(sha256sum "$0" | cut -c1-16)"
if [ -f "$LIB" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
  exit 0
fi
say_fallback() {
  echo "setup: simavr from source not built ($1); the bridge and the virtual Mega link Debian's libsimavr" \
       "(rm -r ${OUT#"$ROOT"/} to try again)"
}
if [ -f "$FAILED" ] && [ "$(head -1 "$FAILED")" = "$want" ]; then
  say_fallback "$(tail -1 "$FAILED")"
  exit 0
fi

fallback() {  # one line, no library: the Makefiles link Debian's libsimavr
  rm -f "$LIB" "$STAMP" "$DESC"
  mkdir -p "$OUT" && printf '%s\n%s\n' "$want" "$1" >"$FAILED"
  say_fallback "$1"
  exit 0
}
rm -f "$FAILED"

[ -n "$version" ] || fallback "the simavr package is not installed"
if ! command -v dpkg-source >/dev/null; then
  if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO=sudo; fi
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends dpkg-dev >/dev/null 2>&1 \
    || fallback "dpkg-dev (dpkg-source) could not be installed"
fi

t0=$(date +%s.%N)
APT=$OUT/apt
rm -rf "$APT" "$OUT/src"
mkdir -p "$APT/sources.list.d" "$APT/lists/partial" "$APT/cache/archives/partial" "$OUT/src" "$OUT/include" || fallback "cannot write $OUT"

# deb-src entries: every enabled deb entry of the machine's apt sources, with Types deb-src
python3 - "$APT" <<'EOF' || fallback "no deb entry in the apt sources to derive a deb-src entry from"
import glob, re, sys
apt = sys.argv[1]
stanzas, lines = [], []
for path in sorted(glob.glob("/etc/apt/sources.list.d/*.sources")):
    for block in re.split(r"\n\s*\n", open(path).read()):
        fields, key = {}, None
        for line in block.splitlines():
            if line.startswith("#") or not line.strip():
                continue
            if line[0] in " \t" and key:              # continuation of a multi-line field (an inline key)
                fields[key] += "\n" + line
                continue
            key, _, value = line.partition(":")
            key = key.strip()
            fields[key] = value.strip()
        if "deb" in fields.get("Types", "").split() and fields.get("Enabled", "yes").lower() != "no":
            keep = [f"{k}: {fields[k]}" for k in ("URIs", "Suites", "Components", "Signed-By", "Trusted") if k in fields]
            stanzas.append("Types: deb-src\n" + "\n".join(keep) + "\n")
for path in ["/etc/apt/sources.list"] + sorted(glob.glob("/etc/apt/sources.list.d/*.list")):
    try:
        text = open(path).read()
    except OSError:
        continue
    for line in text.splitlines():
        if re.match(r"\s*deb\s", line):
            lines.append(re.sub(r"^\s*deb\s", "deb-src ", line))
if not stanzas and not lines:
    sys.exit(1)
open(f"{apt}/sources.list.d/derived.sources", "w").write("\n".join(stanzas))
open(f"{apt}/sources.list", "w").write("\n".join(lines) + "\n")
EOF

APTOPTS=(-o "Dir::Etc::SourceList=$APT/sources.list" -o "Dir::Etc::SourceParts=$APT/sources.list.d"
         -o "Dir::State::Lists=$APT/lists" -o "Dir::Cache=$APT/cache" -o "APT::Sandbox::User=$(id -un)"
         -q=2)
apt-get "${APTOPTS[@]}" update >"$APT/update.log" 2>&1 || fallback "apt-get update of the source indexes failed: $(tail -1 "$APT/update.log")"
# download only (apt checks the files against the signed index), then unpack with Debian's patches
(cd "$OUT/src" && apt-get "${APTOPTS[@]}" source --download-only "simavr=$version") >"$APT/source.log" 2>&1 \
  || fallback "apt-get source simavr=$version failed: $(tail -1 "$APT/source.log")"
dsc=$(ls "$OUT"/src/*.dsc 2>/dev/null | head -1)
[ -n "$dsc" ] || fallback "no .dsc downloaded"
dpkg-source --no-check -x "$dsc" "$OUT/src/simavr" >"$APT/unpack.log" 2>&1 || fallback "dpkg-source -x failed: $(tail -1 "$APT/unpack.log")"
S=$OUT/src/simavr/simavr
[ -f "$S/cores/sim_mega2560.c" ] && [ -f "$S/sim/sim_avr.c" ] || fallback "the source has no sim/ core or atmega2560 core"
t1=$(date +%s.%N)

# the core table: the atmega2560 only (upstream's Makefile generates these two headers from all cores)
upstream=${version%%+*}; upstream=${upstream#*:}
printf '// generated by tools/build_simavr.sh\n#ifndef __SIM_CORE_CONFIG_H__\n#define __SIM_CORE_CONFIG_H__\n#define CONFIG_SIMAVR_VERSION "%s"\n#define CONFIG_MEGA2560 1\n#endif\n' \
  "$upstream" >"$OUT/include/sim_core_config.h"
printf '// generated by tools/build_simavr.sh\n#ifndef __SIM_CORE_DECL_H__\n#define __SIM_CORE_DECL_H__\n#include "sim_core_config.h"\nextern avr_kind_t mega2560;\nextern avr_kind_t * avr_kind[];\n#ifdef AVR_KIND_DECL\navr_kind_t * avr_kind[] = {\n\t&mega2560,\n\tNULL\n};\n#endif\n#endif\n' \
  >"$OUT/include/sim_core_decl.h"
cp "$S"/sim/*.h "$OUT/include/" && mkdir -p "$OUT/include/avr" && cp "$S"/sim/avr/*.h "$OUT/include/avr/" \
  || fallback "cannot copy the headers"

# simavr's own flags (Makefile.common) with the optimisation replaced
FLAGS=(--std=gnu99 $SIMAVR_CFLAGS -Wall -Wextra -Wno-unused-parameter -Wno-unused-result
       -Wno-missing-field-initializers -Wno-sign-compare -I"$OUT/include" -I"$S/sim" -I"$S")
OBJ=$OUT/obj
rm -rf "$OBJ" && mkdir -p "$OBJ"
compile() {  # SOURCE [EXTRA FLAGS...]: one object, or OBJ.failed with the compiler's output
  local f=$1 o=$OBJ/$(basename "${1%.c}").o; shift
  "$CC" "${FLAGS[@]}" "$@" -c "$f" -o "$o" >"$o.log" 2>&1 || mv "$o.log" "$o.failed"
}
jobs=$(nproc 2>/dev/null || echo 2)
for f in $(ls "$S"/sim/sim_*.c "$S"/sim/avr_*.c | LC_ALL=C sort); do
  compile "$f" &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n; done
done
compile "$S/cores/sim_mega2560.c" -DAVR_CORE=1 -I"$S/cores" &
wait
failed=$(ls "$OBJ"/*.failed 2>/dev/null | head -1)
[ -z "$failed" ] || fallback "compiling simavr failed: $(grep -m1 -i error "$failed")"
AR=ar; case " $SIMAVR_CFLAGS " in *" -flto"*) AR=gcc-ar;; esac
rm -f "$LIB"
$AR rcs "$LIB" "$OBJ"/*.o || fallback "$AR failed"
rm -rf "$APT"                   # the source indexes (about 20 MB): not needed once built
echo "$want" >"$STAMP"
echo "$version built from its Debian source package ($SIMAVR_CFLAGS, static)" >"$DESC"
t2=$(date +%s.%N)
awk -v v="$version" -v f="$SIMAVR_CFLAGS" -v l="${LIB#"$ROOT"/}" -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN {
  printf "setup: simavr %s built from its Debian source package (%s) into %s: fetch %.1f s, build %.1f s\n", v, f, l, b - a, c - b }' 
