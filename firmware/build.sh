#!/usr/bin/env bash
# Build the Mega 2560 firmware with the Debian AVR toolchain and print flash/RAM use.
#
#   firmware/build.sh [OUTDIR]        (default: firmware/build)
#
# Needs: gcc-avr avr-libc arduino-core-avr (apt).  ARDUINO_AVR=/path overrides
# the Arduino AVR core location; IPB_FW_PROFILE=1 builds without LTO and
# inlining so that a simavr profile (firmware/sim/fw_sim "profile") can name
# every function.  Flash with:
#   avrdude -p atmega2560 -c wiring -P /dev/ttyACM0 -b 115200 -D -U flash:w:OUTDIR/ipb_daq_fw.hex:i
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
SKETCH="$HERE/ipb_daq_fw"
OUT="${1:-$HERE/build}"
AVR="${ARDUINO_AVR:-/usr/share/arduino/hardware/arduino/avr}"
MCU=atmega2560
FLASH_BYTES=253952   # 256 KiB less the 8 KiB stk500v2 bootloader
RAM_BYTES=8192

for tool in avr-gcc avr-g++ avr-ar avr-objcopy avr-size; do
    command -v "$tool" >/dev/null || { echo "build.sh: error: $tool not found (apt-get install gcc-avr avr-libc)" >&2; exit 2; }
done
[ -f "$AVR/cores/arduino/Arduino.h" ] || { echo "build.sh: error: Arduino AVR core not found at $AVR (apt-get install arduino-core-avr)" >&2; exit 2; }

mkdir -p "$OUT/core" "$OUT/sketch"
OPT=(-flto=auto -fno-fat-lto-objects)
[ "${IPB_FW_PROFILE:-0}" = "1" ] && OPT=(-fno-inline -fno-inline-small-functions)
COMMON=(-mmcu=$MCU -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR
        -Os -g -ffunction-sections -fdata-sections "${OPT[@]}"
        -I"$AVR/cores/arduino" -I"$AVR/variants/mega")
CFLAGS=("${COMMON[@]}" -std=gnu11)
CXXFLAGS=("${COMMON[@]}" -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fno-rtti)
# arduino-core-avr 1.8.7's WString.cpp uses DECIMAL_DIG, which avr-gcc 5.4's
# float.h defines for C99 only, not for C++11.
CORE_CXXFLAGS=("${CXXFLAGS[@]}" -DDECIMAL_DIG=__DECIMAL_DIG__)

# Arduino core.  WInterrupts.c is left out: the sketch owns the INTn vectors
# (one-line ISRs) instead of going through attachInterrupt's function pointers.
rm -f "$OUT/core/core.a"
for src in "$AVR"/cores/arduino/*.c "$AVR"/cores/arduino/*.cpp "$AVR"/cores/arduino/*.S; do
    name="$(basename "$src")"
    [ "$name" = "WInterrupts.c" ] && continue
    case "$name" in
        *.c)   avr-gcc "${CFLAGS[@]}" -w -c "$src" -o "$OUT/core/$name.o" ;;
        *.cpp) avr-g++ "${CORE_CXXFLAGS[@]}" -w -c "$src" -o "$OUT/core/$name.o" ;;
        *.S)   avr-gcc "${COMMON[@]}" -x assembler-with-cpp -c "$src" -o "$OUT/core/$name.o" ;;
    esac
    avr-gcc-ar rcs "$OUT/core/core.a" "$OUT/core/$name.o" 2>/dev/null || avr-ar rcs "$OUT/core/core.a" "$OUT/core/$name.o"
done

# Sketch and its plain-C modules, warnings as errors.
WARN=(-Wall -Wextra -Werror)
for src in "$SKETCH"/src/*.c; do
    avr-gcc "${CFLAGS[@]}" "${WARN[@]}" -c "$src" -o "$OUT/sketch/$(basename "$src").o"
done
# The Arduino IDE compiles a .ino as C++ with Arduino.h included; do the same.
cp "$SKETCH/ipb_daq_fw.ino" "$OUT/sketch/ipb_daq_fw.cpp"
mkdir -p "$OUT/sketch/src" && cp "$SKETCH"/src/*.h "$OUT/sketch/src/"
avr-g++ "${CXXFLAGS[@]}" "${WARN[@]}" -c "$OUT/sketch/ipb_daq_fw.cpp" -o "$OUT/sketch/ipb_daq_fw.cpp.o"

avr-gcc -mmcu=$MCU -Os "${OPT[@]}" -Wl,--gc-sections -o "$OUT/ipb_daq_fw.elf" \
    "$OUT"/sketch/*.o "$OUT/core/core.a" -lm
avr-objcopy -O ihex -R .eeprom "$OUT/ipb_daq_fw.elf" "$OUT/ipb_daq_fw.hex"

# Berkeley format: text data bss -> flash = text + data, RAM (static) = data + bss.
read -r text data bss _ < <(avr-size -B "$OUT/ipb_daq_fw.elf" | tail -n 1)
flash=$((text + data)); ram=$((data + bss))
echo "ipb_daq_fw: flash ${flash} B of ${FLASH_BYTES} B ($((100 * flash / FLASH_BYTES))%), RAM ${ram} B of ${RAM_BYTES} B ($((100 * ram / RAM_BYTES))%) static"
echo "hex: $OUT/ipb_daq_fw.hex"
