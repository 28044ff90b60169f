# The robot firmware: `make` builds the host simulation and the unit tests, `make test` runs them,
# `make freestanding` and `make arm` prove the core needs no C library and builds for a microcontroller.
# Outputs go to $(OUT) (default ../build/firmware). tests/test_firmware.py drives these targets.
CC ?= cc
ARM_CC ?= arm-none-eabi-gcc
OUT ?= ../build/firmware
WARNINGS := -Wall -Wextra -Wpedantic -Werror
CFLAGS ?= -std=c99 -O2 -g $(WARNINGS)
CORE := core/ugv_protocol.c core/ugv_kinematics.c core/ugv_wheel_loop.c core/ugv_firmware.c
HEADERS := $(wildcard core/*.h)
# The MCU build: a Cortex-M4F, as the ESP32's peers (the ESP32 itself needs Espressif's xtensa toolchain).
ARM_FLAGS := -std=c99 -Os -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffreestanding $(WARNINGS)

.PHONY: all sim test lib freestanding arm clean

all: sim $(OUT)/test_core

sim: $(OUT)/ugv-firmware-sim

lib: $(OUT)/libugvcore.so

$(OUT):
	mkdir -p $(OUT)

$(OUT)/ugv-firmware-sim: host/ugv_firmware_sim.c $(CORE) $(HEADERS) | $(OUT)
	$(CC) $(CFLAGS) -o $@ host/ugv_firmware_sim.c $(CORE) -lm

$(OUT)/test_core: tests/test_core.c $(CORE) $(HEADERS) | $(OUT)
	$(CC) $(CFLAGS) -o $@ tests/test_core.c $(CORE) -lm

$(OUT)/libugvcore.so: tests/codec_shim.c $(CORE) $(HEADERS) | $(OUT)
	$(CC) $(CFLAGS) -fPIC -shared -o $@ tests/codec_shim.c $(CORE)

test: $(OUT)/test_core
	$(OUT)/test_core

# The core as a board links it: objects compiled freestanding; their undefined symbols are listed in
# $(OUT)/freestanding/undefined.txt (at most what GCC may call in freestanding code: memcpy, memset).
freestanding: | $(OUT)
	mkdir -p $(OUT)/freestanding
	for f in $(CORE); do $(CC) -std=c99 -Os $(WARNINGS) -ffreestanding -fno-builtin -nostdlib -c $$f \
	  -o $(OUT)/freestanding/$$(basename $$f .c).o || exit 1; done
	$(CC) -r -nostdlib -o $(OUT)/freestanding/core.o $(OUT)/freestanding/ugv_*.o
	nm -u $(OUT)/freestanding/core.o | awk '{print $$NF}' | sort -u > $(OUT)/freestanding/undefined.txt

arm: | $(OUT)
	mkdir -p $(OUT)/arm
	for f in $(CORE); do $(ARM_CC) $(ARM_FLAGS) -c $$f -o $(OUT)/arm/$$(basename $$f .c).o || exit 1; done
	arm-none-eabi-size $(OUT)/arm/*.o

clean:
	rm -rf $(OUT)
