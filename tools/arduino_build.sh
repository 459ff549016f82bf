#!/usr/bin/env bash
# Build an Arduino sketch folder for arduino:avr:mega the way arduino-cli does (its platform.txt
# recipe: core compiled into core.a, the .ino with <Arduino.h> prepended, src/ recursively, -Os,
# LTO, gc-sections), against Debian's Arduino AVR core (package arduino-core-avr, 1.8.7). It
# proves the sketch layout builds with the Arduino core and gives an ELF the rig can run under
# simavr, and beside it OUT.hex, the Intel HEX arduino-cli writes for uploading (hil flash, avrdude);
# arduino-cli itself is not packaged for Debian.
#   tools/arduino_build.sh SKETCH_DIR OUT.elf
set -euo pipefail
sketch=${1:?usage: arduino_build.sh SKETCH_DIR OUT.elf}
out=${2:?usage: arduino_build.sh SKETCH_DIR OUT.elf}
# the core's folder as the package installed it (ARDUINO_AVR_DIR overrides)
core=${ARDUINO_AVR_DIR:-$(dpkg -L arduino-core-avr 2>/dev/null | sed -n 's|/cores/arduino/Arduino.h$||p' | head -n 1)}
if [ -z "$core" ] || [ ! -f "$core/cores/arduino/Arduino.h" ]; then
  echo "arduino_build: no Arduino AVR core${core:+ at $core} (install arduino-core-avr: tools/setup.sh)" >&2
  exit 2
fi
name=$(basename "$sketch")
ino="$sketch/$name.ino"
[ -f "$ino" ] || { echo "arduino_build: $ino not found (a sketch folder holds NAME/NAME.ino)" >&2; exit 2; }

obj=$(dirname "$out")/arduino-obj
rm -rf "$obj" && mkdir -p "$obj/core" "$obj/sketch"
# arduino:avr:mega (boards.txt mega.build.*) and platform.txt's flags; DECIMAL_DIG: gcc 5.4 and
# WString.cpp (shared/notes/toolchain.md)
defs=(-mmcu=atmega2560 -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR
      -DDECIMAL_DIG=__DECIMAL_DIG__)
incs=(-I"$core/cores/arduino" -I"$core/variants/mega")
cflags=(-c -g -Os -w -std=gnu11 -ffunction-sections -fdata-sections -flto -fno-fat-lto-objects)
cxxflags=(-c -g -Os -w -std=gnu++11 -fpermissive -fno-exceptions -ffunction-sections -fdata-sections
          -fno-threadsafe-statics -Wno-error=narrowing -flto)
sflags=(-c -g -x assembler-with-cpp -flto)

compile() {  # compile SRC OBJ [extra include]
  local src=$1 o=$2
  case "$src" in
    *.c)   avr-gcc "${cflags[@]}" "${defs[@]}" "${incs[@]}" "${@:3}" "$src" -o "$o" ;;
    *.cpp) avr-g++ "${cxxflags[@]}" "${defs[@]}" "${incs[@]}" "${@:3}" "$src" -o "$o" ;;
    *.S)   avr-gcc "${sflags[@]}" "${defs[@]}" "${incs[@]}" "${@:3}" "$src" -o "$o" ;;
  esac
}

for src in "$core"/cores/arduino/*.c "$core"/cores/arduino/*.cpp "$core"/cores/arduino/*.S; do
  [ -e "$src" ] || continue
  compile "$src" "$obj/core/$(basename "$src").o"
done
avr-gcc-ar rcs "$obj/core.a" "$obj"/core/*.o

{ echo '#include <Arduino.h>'; echo "#line 1 \"$name.ino\""; cat "$ino"; } > "$obj/sketch/$name.ino.cpp"
compile "$obj/sketch/$name.ino.cpp" "$obj/sketch/$name.ino.cpp.o" -I"$sketch"
while IFS= read -r -d '' src; do
  rel=${src#"$sketch/"}
  compile "$src" "$obj/sketch/${rel//\//_}.o" -I"$(dirname "$src")"
done < <(find "$sketch/src" -type f \( -name '*.c' -o -name '*.cpp' -o -name '*.S' \) -print0 2>/dev/null)

avr-gcc -w -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections -mmcu=atmega2560 -o "$out" \
  "$obj"/sketch/*.o "$obj/core.a" -L"$obj" -lm
avr-objcopy -O ihex -R .eeprom "$out" "${out%.elf}.hex"     # platform.txt's recipe.objcopy.hex.pattern
avr-size -A "$out" | awk '$1==".text"{t=$2} $1==".data"{d=$2} $1==".bss"{b=$2} $1==".noinit"{n=$2}
  END{printf "sketch (Arduino core): flash %d B, static SRAM %d B\n", t+d, d+b+n}'
