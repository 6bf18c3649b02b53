# Proof that the fixed-point core needs no floating point: a minimal
# firmware (tests/firmware/fw_main.c) linked against the FIXED=1 library for
# Cortex-M4 with -mfloat-abi=soft and --gc-sections must contain no soft-float
# helper and no libm function. Also reports its code size.
NOFLOAT_B := build/m4-fixed
NOFLOAT_CFLAGS := -O2 -mcpu=cortex-m4 -mthumb -mfloat-abi=soft -ffunction-sections -fdata-sections
.PHONY: check-nofloat
check-nofloat:
	@sh scripts/deps.sh gcc-arm-none-eabi libnewlib-arm-none-eabi
	@$(MAKE) --no-print-directory FIXED=1 B=$(NOFLOAT_B) CROSS_COMPILE=arm-none-eabi- PIC= \
	  CFLAGS="$(NOFLOAT_CFLAGS)" $(NOFLOAT_B)/libdhpsf.a >/dev/null
	@arm-none-eabi-gcc $(NOFLOAT_CFLAGS) -std=c99 -Iinclude tests/firmware/fw_main.c $(NOFLOAT_B)/libdhpsf.a \
	  --specs=nosys.specs -Wl,--gc-sections -o $(NOFLOAT_B)/fw.elf
	@sh tests/firmware/check_nofloat.sh $(NOFLOAT_B)/fw.elf
EXTRA_CHECK_DEPS += check-nofloat
