# Firmware build: generated headers, the AVR ELF/HEX, the host binary and the host core library.
#   make -C firmware BUILD=/abs/build PYTHON=/abs/.venv/bin/python [avr host sizes budget sketch]
#   make -C firmware ... robot   -> $(BUILD)/robot/mecanum_hil_robot.elf (boards/robot: drivers on pins)
# Variables: BAUD (250000, 500000, 1000000), AVR_OPT (-O2 or -Os), VARIANT (fault preset, core/fault_inject.h),
# EXTRA_DEFS (raw -D flags), V=1 (print every command). A variant is built into its own BUILD dir, e.g.
#   make -C firmware BUILD=/tmp/slow VARIANT=slow_step avr

FW_DIR   := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
ROOT     := $(abspath $(FW_DIR)/..)
BUILD    ?= $(ROOT)/build
PYTHON   ?= python3
PARAMS   ?= $(FW_DIR)/params.toml
TOLERANCES ?= $(ROOT)/hil/tolerances.toml
PINMAP   ?= $(FW_DIR)/boards/robot/pinmap.toml
GEN_TOOL := $(ROOT)/tools/gen_params.py
# the board's clock, the link's baud (params.toml [constants], the one place; make BAUD=... overrides it)
# and the static SRAM budget (hil/tolerances.toml [resources]), read by the generator: no copy here
MAKE_VARS := $(shell $(PYTHON) $(GEN_TOOL) make-vars --toml $(PARAMS) --tolerances $(TOLERANCES) || echo FAILED)
ifneq ($(filter FAILED,$(MAKE_VARS)),)
$(error tools/gen_params.py make-vars could not read $(PARAMS) or $(TOLERANCES): see the message above)
endif
$(foreach v,$(MAKE_VARS),$(eval GEN_$(v)))
F_CPU_HZ := $(GEN_F_CPU_HZ)
BAUD     ?= $(GEN_BAUD)
SRAM_STATIC_BYTES := $(GEN_SRAM_STATIC_BYTES)
AVR_OPT  ?= -O2
VARIANT  ?=
EXTRA_DEFS ?=
# V=1 prints every command; by default one short line per file
V ?= 0
ifeq ($(V),1)
Q :=
say = @true
else
Q := @
say = @printf '  %-9s %s\n' $(1) $(patsubst $(ROOT)/%,%,$(2))
endif

DIALECT  := $(ROOT)/hil/dialect/mecanum_hil.xml
GEN      := $(BUILD)/gen/c
MAV_STAMP := $(GEN)/mecanum_hil/mavlink.h
PARAMS_H := $(GEN)/params_gen.h
SIN_H    := $(GEN)/sin_table_gen.h

# fault presets (see core/fault_inject.h)
VARIANT_DEFS_none :=
VARIANT_DEFS_slow_step  := -DMH_FAULT_SLOW_STEP=30000
VARIANT_DEFS_gain       := -DMH_FAULT_GAIN_SCALE=0.25f
VARIANT_DEFS_cheap_trig := -DMH_FAULT_CHEAP_TRIG
VARIANT_DEFS_stack_probe := -DMH_FAULT_STACK_PROBE=1500
ifneq ($(VARIANT),)
ifeq ($(origin VARIANT_DEFS_$(VARIANT)),undefined)
$(error unknown VARIANT '$(VARIANT)': use slow_step, gain, cheap_trig or stack_probe (or EXTRA_DEFS=-D...))
endif
endif
FAULT_DEFS := $(VARIANT_DEFS_$(VARIANT)) $(EXTRA_DEFS)
# MAVLink 2 signing (core/signing.*): SIGNING_KEY_FILE=/abs/key (32 raw bytes, mode 0600) bakes the
# key into flash; REQUIRE_SIGNED=1 (default) then rejects unsigned PARAM_SET / HIL_RESET. The flag
# below only marks the build id (never the key itself).
SIGNING_KEY_FILE ?=
REQUIRE_SIGNED ?= 1
ifneq ($(SIGNING_KEY_FILE),)
FAULT_DEFS += -DMH_SIGNED_BUILD=$(REQUIRE_SIGNED)
endif
# Outputs that carry a key (signing_key.h, objects, ELF, HEX, host binary and library of a key
# build, everything of the fuzz builds) are created under umask 077 and then chmod go-rwx (a
# rebuilt file keeps its old mode otherwise): readable by their owner only.
# $(call secret_pre,KEYED) / $(call secret_post,KEYED,FILE): KEYED non-empty = a key build.
secret_pre = $(if $(1),umask 077;)
secret_post = $(if $(1),@chmod go-rwx $(2))
KEYED := $(SIGNING_KEY_FILE)

CORE_SRC := $(wildcard $(FW_DIR)/core/*.cpp)
CORE_HDR := $(wildcard $(FW_DIR)/core/*.h)
INCLUDES := -I$(FW_DIR)/core -I$(GEN)
COMMON_FLAGS := -std=gnu++14 -Wall -Wextra -Wno-address-of-packed-member $(FAULT_DEFS)

# ---- AVR ----------------------------------------------------------------
AVR_CXX  := avr-g++
AVR_DIR  := $(BUILD)/avr
AVR_ELF  := $(AVR_DIR)/mecanum_hil.elf
AVR_HEX  := $(AVR_DIR)/mecanum_hil.hex
AVR_SRC  := $(CORE_SRC) $(FW_DIR)/boards/avr/board_avr.cpp $(FW_DIR)/boards/avr/board_hil.cpp \
            $(FW_DIR)/boards/avr/main_avr.cpp
# -g: debug info only (flash and code are the same), for hil bench --hot's source lines
AVR_FLAGS := -mmcu=atmega2560 -DF_CPU=$(F_CPU_HZ)UL -DBAUD=$(BAUD)UL $(AVR_OPT) -g $(COMMON_FLAGS) \
             -fno-exceptions -fno-rtti -fno-threadsafe-statics -ffunction-sections -fdata-sections \
             -flto -Wno-unused-parameter
AVR_LDFLAGS := -mmcu=atmega2560 $(AVR_OPT) -g -flto -Wl,--gc-sections -lm
# the board's float add/sub/mul (boards/avr/fast_float.S, bit-identical to avr-libc's, faster)
AVR_ASM  := $(FW_DIR)/boards/avr/fast_float.S
AVR_OBJ  := $(patsubst $(FW_DIR)/%.cpp,$(AVR_DIR)/obj/%.o,$(AVR_SRC)) \
            $(patsubst $(FW_DIR)/%.S,$(AVR_DIR)/obj/%.o,$(AVR_ASM))

# ---- host ---------------------------------------------------------------
HOST_CXX := g++
HOST_DIR := $(BUILD)/host
HOST_BIN := $(HOST_DIR)/mecanum_hil_host
HOST_LIB := $(HOST_DIR)/libmecanum_core.so
HOST_FLAGS := -O2 -g $(COMMON_FLAGS) -ffp-contract=off -fno-fast-math -fPIC -I$(FW_DIR)/boards/host
HOST_BIN_SRC := $(CORE_SRC) $(FW_DIR)/boards/host/board_host.cpp $(FW_DIR)/boards/host/main_host.cpp
HOST_LIB_SRC := $(filter-out $(FW_DIR)/core/app.cpp $(FW_DIR)/core/link.cpp,$(CORE_SRC)) \
                $(FW_DIR)/boards/host/capi.cpp $(FW_DIR)/boards/host/board_host.cpp
HOST_BIN_OBJ := $(patsubst $(FW_DIR)/%.cpp,$(HOST_DIR)/obj/%.o,$(HOST_BIN_SRC))
HOST_LIB_OBJ := $(patsubst $(FW_DIR)/%.cpp,$(HOST_DIR)/obj/%.o,$(HOST_LIB_SRC))

.PHONY: all avr host robot sizes budget sketch gen clean
all: avr host robot

gen: $(MAV_STAMP) $(PARAMS_H) $(SIN_H)

# the dialect includes pymavlink's minimal.xml: stage both where mavgen resolves the include
STAGED_XML := $(BUILD)/gen/xml/mecanum_hil.xml
$(MAV_STAMP): $(DIALECT)
	@mkdir -p $(GEN)
	$(call say,GEN,$(GEN)/mecanum_hil)
	$(Q)cd $(ROOT) && $(PYTHON) -m hil.dialect --stage $(BUILD)/gen/xml >/dev/null
	$(Q)$(PYTHON) -m pymavlink.tools.mavgen --lang=C --wire-protocol=2.0 --output=$(GEN) $(STAGED_XML) >/dev/null
	@touch $@

$(PARAMS_H): $(PARAMS) $(DIALECT) $(GEN_TOOL)
	@mkdir -p $(GEN)
	$(call say,GEN,$@)
	$(Q)$(PYTHON) $(GEN_TOOL) params --toml $(PARAMS) --dialect $(DIALECT) --out $@

$(SIN_H): $(PARAMS) $(GEN_TOOL)
	@mkdir -p $(GEN)
	$(call say,GEN,$@)
	$(Q)$(PYTHON) $(GEN_TOOL) sin-table --toml $(PARAMS) --out $@

# build id: CRC-32 of the firmware sources and headers a build is made from plus its flags (each
# board's id covers the core and its own board folders only: editing one board moves no other's id)
FW_SOURCES := $(sort $(CORE_SRC) $(CORE_HDR) $(wildcard $(FW_DIR)/boards/*/*.cpp $(FW_DIR)/boards/*/*.h $(FW_DIR)/boards/*/*.S) $(PARAMS) $(DIALECT))
board_sources = $(wildcard $(foreach b,$(1),$(FW_DIR)/boards/$(b)/*.cpp $(FW_DIR)/boards/$(b)/*.h $(FW_DIR)/boards/$(b)/*.S))
AVR_ID_SOURCES := $(sort $(CORE_SRC) $(CORE_HDR) $(call board_sources,avr) $(PARAMS) $(DIALECT))
HOST_ID_SOURCES := $(sort $(CORE_SRC) $(CORE_HDR) $(call board_sources,host) $(PARAMS) $(DIALECT))
ROBOT_ID_SOURCES := $(sort $(CORE_SRC) $(CORE_HDR) $(call board_sources,avr robot) $(PINMAP) $(PARAMS) $(DIALECT))
$(AVR_DIR)/build_id.h: $(AVR_ID_SOURCES) $(GEN_TOOL) FORCE
	@mkdir -p $(dir $@)
	@$(PYTHON) $(GEN_TOOL) build-id --out $@ --flags "$(AVR_FLAGS)" $(AVR_ID_SOURCES)
$(HOST_DIR)/build_id.h: $(HOST_ID_SOURCES) $(GEN_TOOL) FORCE
	@mkdir -p $(dir $@)
	@$(PYTHON) $(GEN_TOOL) build-id --out $@ --flags "$(HOST_FLAGS)" $(HOST_ID_SOURCES)
FORCE:

# ---- AVR rules ----
avr: $(AVR_ELF) $(AVR_HEX)

$(AVR_DIR)/obj/%.o: $(FW_DIR)/%.cpp $(MAV_STAMP) $(PARAMS_H) $(SIN_H) $(AVR_DIR)/build_id.h
	@mkdir -p $(dir $@)
	$(call say,CXX-avr,$<)
	$(Q)$(call secret_pre,$(KEYED))$(AVR_CXX) $(AVR_FLAGS) $(INCLUDES) -I$(AVR_DIR) -MMD -MP -c $< -o $@
	$(call secret_post,$(KEYED),$@)

$(AVR_ELF): $(AVR_OBJ)
	$(call say,LINK,$@)
	$(Q)$(call secret_pre,$(KEYED))$(AVR_CXX) $(AVR_FLAGS) $^ $(AVR_LDFLAGS) -o $@
	$(call secret_post,$(KEYED),$@)
	@t=$$(avr-objdump -h $@ | awk '$$2==".text"{print $$3}'); l=$$(avr-objdump -h $@ | awk '$$2==".data"{print $$5}'); \
	  if [ $$((0x$$t)) -ne $$((0x$$l)) ]; then echo "error: .data LMA 0x$$l != .text size 0x$$t (simavr would load .data wrong)"; exit 1; fi
	@c=$$(avr-nm $@ | awk '$$3=="__ctors_start"{print $$1}'); if [ $$((0x$$c)) -ge $$((0x10000)) ]; then \
	  echo "error: .progmem ends at 0x$$c, above 64 KB (lpm reads of the near tables would fail): move big tables to MH_ROM_FAR"; exit 1; fi

$(AVR_HEX): $(AVR_ELF)
	$(call say,HEX,$@)
	$(Q)$(call secret_pre,$(KEYED))avr-objcopy -O ihex -R .eeprom $< $@
	$(call secret_post,$(KEYED),$@)

sizes: $(AVR_ELF)
	@avr-size -A $(AVR_ELF) | awk '$$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{n=$$2} \
	  END{s=d+b+n; printf "flash %d B (.text %d + .data %d), static SRAM %d B (.data %d + .bss %d + .noinit %d) of 8192\n", t+d, t, d, s, d, b, n; \
	  if (s>$(SRAM_STATIC_BYTES)){print "error: static SRAM " s " B > $(SRAM_STATIC_BYTES) B budget (hil/tolerances.toml)"; exit 1}}'

budget:
	@$(PYTHON) $(GEN_TOOL) budget --toml $(PARAMS) --dialect $(DIALECT) --baud $(BAUD)

# ---- robot rules: the AVR board's UART/clock/idle (boards/avr/board_avr.cpp) + boards/robot ----
ROBOT_DIR := $(BUILD)/robot
ROBOT_ELF := $(ROBOT_DIR)/mecanum_hil_robot.elf
ROBOT_HEX := $(ROBOT_DIR)/mecanum_hil_robot.hex
ROBOT_SRC := $(CORE_SRC) $(FW_DIR)/boards/avr/board_avr.cpp $(FW_DIR)/boards/avr/main_avr.cpp \
             $(wildcard $(FW_DIR)/boards/robot/*.cpp)
ROBOT_OBJ := $(patsubst $(FW_DIR)/%.cpp,$(ROBOT_DIR)/obj/%.o,$(ROBOT_SRC)) $(ROBOT_DIR)/obj/boards/avr/fast_float.o
ROBOT_FLAGS := $(AVR_FLAGS) -I$(FW_DIR)/boards/avr -I$(FW_DIR)/boards/robot
# the board's pin header, generated from pinmap.toml (the one place the pins live; nothing of it committed)
ROBOT_PINS_H := $(ROBOT_DIR)/pins.h
robot: $(ROBOT_ELF) $(ROBOT_HEX)
$(ROBOT_PINS_H): $(PINMAP) $(ROOT)/tools/gen_pins.py
	$(call say,GEN,$@)
	$(Q)$(PYTHON) $(ROOT)/tools/gen_pins.py --pinmap $(PINMAP) --out $@
$(ROBOT_DIR)/build_id.h: $(ROBOT_ID_SOURCES) $(GEN_TOOL) FORCE
	@mkdir -p $(dir $@)
	@$(PYTHON) $(GEN_TOOL) build-id --out $@ --flags "$(ROBOT_FLAGS)" $(ROBOT_ID_SOURCES)
$(ROBOT_DIR)/signing_key.h: FORCE
	@mkdir -p $(dir $@)
	@$(SIGNING_GEN)
$(ROBOT_DIR)/obj/core/signing.o: $(ROBOT_DIR)/signing_key.h
$(ROBOT_DIR)/obj/%.o: $(FW_DIR)/%.cpp $(MAV_STAMP) $(PARAMS_H) $(SIN_H) $(ROBOT_DIR)/build_id.h $(ROBOT_PINS_H)
	@mkdir -p $(dir $@)
	$(call say,CXX-robot,$<)
	$(Q)$(call secret_pre,$(KEYED))$(AVR_CXX) $(ROBOT_FLAGS) $(INCLUDES) -I$(ROBOT_DIR) -MMD -MP -c $< -o $@
	$(call secret_post,$(KEYED),$@)
$(ROBOT_DIR)/obj/%.o: $(FW_DIR)/%.S
	@mkdir -p $(dir $@)
	$(call say,AS-avr,$<)
	$(Q)avr-gcc -mmcu=atmega2560 -g -MMD -MP -c -x assembler-with-cpp $< -o $@
$(ROBOT_ELF): $(ROBOT_OBJ)
	$(call say,LINK,$@)
	$(Q)$(call secret_pre,$(KEYED))$(AVR_CXX) $(ROBOT_FLAGS) $^ $(AVR_LDFLAGS) -o $@
	$(call secret_post,$(KEYED),$@)
	@t=$$(avr-objdump -h $@ | awk '$$2==".text"{print $$3}'); l=$$(avr-objdump -h $@ | awk '$$2==".data"{print $$5}'); \
	  if [ $$((0x$$t)) -ne $$((0x$$l)) ]; then echo "error: .data LMA 0x$$l != .text size 0x$$t (simavr would load .data wrong)"; exit 1; fi
$(ROBOT_HEX): $(ROBOT_ELF)
	$(call say,HEX,$@)
	$(Q)$(call secret_pre,$(KEYED))avr-objcopy -O ihex -R .eeprom $< $@
	$(call secret_post,$(KEYED),$@)
-include $(ROBOT_OBJ:.o=.d)
# the robot board's drivers without the core app (tests/firmware/programs/robot_drivers.cpp)
ROBOT_DRIVERS_ELF := $(ROBOT_DIR)/robot_drivers.elf
ROBOT_DRIVERS_OBJ := $(ROBOT_DIR)/obj/tests/robot_drivers.o $(ROBOT_DIR)/obj/boards/avr/board_avr.o \
                     $(patsubst $(FW_DIR)/%.cpp,$(ROBOT_DIR)/obj/%.o,$(wildcard $(FW_DIR)/boards/robot/*.cpp))
.PHONY: robot-drivers
robot-drivers: $(ROBOT_DRIVERS_ELF)
$(ROBOT_DIR)/obj/tests/%.o: $(ROOT)/tests/firmware/programs/%.cpp $(MAV_STAMP) $(PARAMS_H) $(SIN_H) $(ROBOT_DIR)/build_id.h \
                           $(ROBOT_PINS_H)
	@mkdir -p $(dir $@)
	$(call say,CXX-robot,$<)
	$(Q)$(AVR_CXX) $(ROBOT_FLAGS) $(INCLUDES) -I$(ROBOT_DIR) -MMD -MP -c $< -o $@
$(ROBOT_DRIVERS_ELF): $(ROBOT_DRIVERS_OBJ)
	$(call say,LINK,$@)
	$(Q)$(AVR_CXX) $(ROBOT_FLAGS) $^ $(AVR_LDFLAGS) -o $@
-include $(ROBOT_DRIVERS_OBJ:.o=.d)

# ---- host rules ----
host: $(HOST_BIN) $(HOST_LIB)

$(HOST_DIR)/obj/%.o: $(FW_DIR)/%.cpp $(MAV_STAMP) $(PARAMS_H) $(SIN_H) $(HOST_DIR)/build_id.h
	@mkdir -p $(dir $@)
	$(call say,CXX-host,$<)
	$(Q)$(call secret_pre,$(KEYED))$(HOST_CXX) $(HOST_FLAGS) $(INCLUDES) -I$(HOST_DIR) -MMD -MP -c $< -o $@
	$(call secret_post,$(KEYED),$@)

$(HOST_BIN): $(HOST_BIN_OBJ)
	$(call say,LINK,$@)
	$(Q)$(call secret_pre,$(KEYED))$(HOST_CXX) $(HOST_FLAGS) $^ -lm -o $@
	$(call secret_post,$(KEYED),$@)

$(HOST_LIB): $(HOST_LIB_OBJ)
	$(call say,LINK,$@)
	$(Q)$(call secret_pre,$(KEYED))$(HOST_CXX) -shared $(HOST_FLAGS) $^ -lm -o $@
	$(call secret_post,$(KEYED),$@)

# ---- Arduino sketch (for arduino-cli / IDE): a self-contained copy under $(BUILD)/sketch ----
SKETCH := $(BUILD)/sketch/mecanum_hil
sketch: $(MAV_STAMP) $(PARAMS_H) $(SIN_H) $(AVR_DIR)/build_id.h
	@rm -rf $(SKETCH) && mkdir -p $(SKETCH)/src
	$(Q)cp $(FW_DIR)/mecanum_hil/mecanum_hil.ino $(SKETCH)/
	$(Q)cp $(FW_DIR)/core/*.h $(FW_DIR)/core/*.cpp $(FW_DIR)/boards/avr/board_avr.cpp $(FW_DIR)/boards/avr/board_avr.h \
	  $(FW_DIR)/boards/avr/board_hil.cpp $(AVR_ASM) $(SKETCH)/src/
	$(Q)cp -r $(GEN)/. $(SKETCH)/src/
	$(Q)cp $(AVR_DIR)/build_id.h $(AVR_DIR)/signing_key.h $(SKETCH)/src/
	@echo "sketch ready: arduino-cli compile --fqbn arduino:avr:mega $(SKETCH)"

# the same sketch built like arduino-cli would, against Debian's Arduino AVR core (arduino-core-avr)
SKETCH_ELF := $(BUILD)/sketch/mecanum_hil.elf
.PHONY: sketch-elf
sketch-elf: sketch
	$(call say,SKETCH,$(SKETCH_ELF))
	$(Q)$(ROOT)/tools/arduino_build.sh $(SKETCH) $(SKETCH_ELF)

clean:
	rm -rf $(AVR_DIR) $(HOST_DIR) $(ROBOT_DIR) $(GEN) $(BUILD)/sketch

-include $(AVR_OBJ:.o=.d) $(HOST_BIN_OBJ:.o=.d) $(HOST_LIB_OBJ:.o=.d)

# ---- AVR stage benchmark (firmware/bench/stage_cycles.cpp; run with python -m hil.bench.stage_cycles) ----
BENCH_ELF := $(AVR_DIR)/stage_cycles.elf
BENCH_OBJ := $(patsubst $(FW_DIR)/%.cpp,$(AVR_DIR)/obj/%.o,$(filter-out $(FW_DIR)/core/app.cpp $(FW_DIR)/core/link.cpp,$(CORE_SRC)) \
             $(FW_DIR)/boards/avr/board_avr.cpp $(FW_DIR)/boards/avr/board_hil.cpp $(FW_DIR)/bench/stage_cycles.cpp) \
             $(AVR_DIR)/obj/boards/avr/fast_float.o
.PHONY: bench-avr
bench-avr: $(BENCH_ELF)
$(BENCH_ELF): $(BENCH_OBJ)
	$(call say,LINK,$@)
	$(Q)$(AVR_CXX) $(AVR_FLAGS) $^ $(AVR_LDFLAGS) -o $@

# ---- AVR assembler sources (boards/avr/fast_float.S) ----
$(AVR_DIR)/obj/%.o: $(FW_DIR)/%.S
	@mkdir -p $(dir $@)
	$(call say,AS-avr,$<)
	$(Q)avr-gcc -mmcu=atmega2560 -g -MMD -MP -c -x assembler-with-cpp $< -o $@

# ---- fast float check (tests/firmware/programs/float_check.cpp; run with its float_check.py) ----
TEST_PROGRAMS := $(ROOT)/tests/firmware/programs
$(AVR_DIR)/obj/tests/%.o: $(TEST_PROGRAMS)/%.cpp $(MAV_STAMP) $(PARAMS_H) $(SIN_H) $(AVR_DIR)/build_id.h
	@mkdir -p $(dir $@)
	$(call say,CXX-avr,$<)
	$(Q)$(AVR_CXX) $(AVR_FLAGS) $(INCLUDES) -I$(AVR_DIR) -MMD -MP -c $< -o $@
$(AVR_DIR)/obj/tests/%.o: $(TEST_PROGRAMS)/%.S
	@mkdir -p $(dir $@)
	$(call say,AS-avr,$<)
	$(Q)avr-gcc -mmcu=atmega2560 -g -MMD -MP -c -x assembler-with-cpp $< -o $@
FLOAT_CHECK_ELF := $(AVR_DIR)/float_check.elf
FLOAT_CHECK_OBJ := $(AVR_DIR)/obj/tests/float_check.o $(AVR_DIR)/obj/tests/float_ref.o \
                   $(AVR_DIR)/obj/boards/avr/fast_float.o $(AVR_DIR)/obj/boards/avr/board_avr.o \
                   $(AVR_DIR)/obj/boards/avr/board_hil.o
.PHONY: float-check
float-check: $(FLOAT_CHECK_ELF)
$(FLOAT_CHECK_ELF): $(FLOAT_CHECK_OBJ)
	$(call say,LINK,$@)
	$(Q)$(AVR_CXX) $(AVR_FLAGS) $^ $(AVR_LDFLAGS) -o $@
-include $(FLOAT_CHECK_OBJ:.o=.d)

# ---- MAVLink CRC check (tests/firmware/programs/crc_check.cpp; run by tests/firmware/test_firmware_crc.py) ----
CRC_CHECK_ELF := $(AVR_DIR)/crc_check.elf
.PHONY: crc-check
crc-check: $(CRC_CHECK_ELF)
$(CRC_CHECK_ELF): $(AVR_DIR)/obj/tests/crc_check.o $(AVR_DIR)/obj/core/crc_table.o
	$(call say,LINK,$@)
	$(Q)$(AVR_CXX) $(AVR_FLAGS) $^ $(AVR_LDFLAGS) -o $@

# ---- libFuzzer target (firmware/fuzz/): real link.cpp + app.cpp + core on the fuzz board ----
#   make -C firmware BUILD=/abs/build PYTHON=... fuzz                -> $(BUILD)/fuzz/fuzz_link
#   make -C firmware BUILD=/abs/build PYTHON=... FUZZ_SIGNED=1 fuzz  -> $(BUILD)/fuzz-signed/fuzz_link
# Unsigned: no key, REQUIRE_SIGNED 0 (every handler takes unsigned frames). Signed: a throw-away
# key, REQUIRE_SIGNED 1, and the harness signs the signed-flagged frames of the CRC-fixed pass
# with it, so the parameter and reset handlers are reached on both. tools/fuzz.sh runs both and
# reports edges per handler (libFuzzer -print_coverage). Needs clang with compiler-rt (Debian:
# clang libclang-rt-14-dev).
FUZZ_CXX   ?= clang++
FUZZ_SIGNED ?= 0
FUZZ_DIR   := $(BUILD)/fuzz$(if $(filter 1,$(FUZZ_SIGNED)),-signed)
FUZZ_BIN   := $(FUZZ_DIR)/fuzz_link
FUZZ_OBJ_DIR := $(FUZZ_DIR)/obj
FUZZ_SAN   := -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
# -fno-inline: every handler stays a function of its own in the coverage report
FUZZ_FLAGS := -O1 -g $(COMMON_FLAGS) -ffp-contract=off -fno-fast-math -fno-omit-frame-pointer -fno-inline \
              -I$(FW_DIR)/fuzz -I$(FUZZ_DIR)
FUZZ_SRC   := $(CORE_SRC) $(FW_DIR)/fuzz/board_fuzz.cpp $(FW_DIR)/fuzz/fuzz_link.cpp
FUZZ_OBJ   := $(patsubst $(FW_DIR)/%.cpp,$(FUZZ_OBJ_DIR)/%.o,$(FUZZ_SRC))
.PHONY: fuzz
fuzz: $(FUZZ_BIN)
$(FUZZ_DIR)/build_id.h: $(FW_SOURCES) $(GEN_TOOL) FORCE
	@mkdir -p $(dir $@)
	@$(PYTHON) $(GEN_TOOL) build-id --out $@ --flags "$(FUZZ_FLAGS)" $(FW_SOURCES)
$(FUZZ_OBJ_DIR)/%.o: $(FW_DIR)/%.cpp $(MAV_STAMP) $(PARAMS_H) $(SIN_H) $(FUZZ_DIR)/build_id.h
	@mkdir -p $(dir $@)
	$(call say,CXX-fuzz,$<)
	$(Q)$(call secret_pre,1)$(FUZZ_CXX) $(FUZZ_FLAGS) $(FUZZ_SAN) $(INCLUDES) -MMD -MP -c $< -o $@
	$(call secret_post,1,$@)
$(FUZZ_BIN): $(FUZZ_OBJ)
	$(call say,LINK,$@)
	$(Q)$(call secret_pre,1)$(FUZZ_CXX) $(FUZZ_FLAGS) $(FUZZ_SAN) $^ -lm -o $@
	$(call secret_post,1,$@)
-include $(FUZZ_OBJ:.o=.d)

# ---- signing key header per build dir (always generated: "no key" is a header too) ----
SIGNING_GEN = cd $(ROOT) && $(PYTHON) -m hil.signing header --require-signed $(REQUIRE_SIGNED) \
              $(if $(SIGNING_KEY_FILE),--key $(abspath $(SIGNING_KEY_FILE))) --out $@
$(AVR_DIR)/signing_key.h $(HOST_DIR)/signing_key.h: FORCE
	@mkdir -p $(dir $@)
	@$(SIGNING_GEN)
$(AVR_DIR)/obj/core/signing.o: $(AVR_DIR)/signing_key.h
$(HOST_DIR)/obj/core/signing.o: $(HOST_DIR)/signing_key.h
sketch: $(AVR_DIR)/signing_key.h
# the signed fuzz build has a key (made once under build/fuzz-signed); the unsigned one has none
ifeq ($(FUZZ_SIGNED),1)
FUZZ_KEY := $(FUZZ_DIR)/fuzz.key
$(FUZZ_KEY):
	@mkdir -p $(dir $@)
	@cd $(ROOT) && $(PYTHON) -m hil.signing keygen $@ >/dev/null
$(FUZZ_DIR)/signing_key.h: $(FUZZ_KEY)
	@cd $(ROOT) && $(PYTHON) -m hil.signing header --require-signed 1 --key $(FUZZ_KEY) --out $@
else
$(FUZZ_DIR)/signing_key.h: FORCE
	@mkdir -p $(dir $@)
	@cd $(ROOT) && $(PYTHON) -m hil.signing header --require-signed 0 --out $@
endif
$(FUZZ_OBJ_DIR)/core/signing.o $(FUZZ_OBJ_DIR)/fuzz/fuzz_link.o: $(FUZZ_DIR)/signing_key.h
