# ECU integration example for the generated C controller.
#   make            host build with gcc, run over the recorded feed
#   make arm        Cortex-M4F object (arm-none-eabi-gcc) and its size report
# GENERATED points at the folder written by `mpcgen build`.
GENERATED ?= ../../../generated/transient-hydraulic
PREFIX    ?= tcc_transient_hydraulic
CFLAGS    = -std=c99 -Wall -Wextra -Werror -pedantic -O2 -I$(GENERATED)
ARMFLAGS  = -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 -ffreestanding -fno-math-errno

.PHONY: all run arm clean
all: run

ecu_loop: main.c $(GENERATED)/$(PREFIX).c $(GENERATED)/$(PREFIX).h
	gcc $(CFLAGS) main.c $(GENERATED)/$(PREFIX).c -o $@

run: ecu_loop
	./ecu_loop < sensor_feed.txt > commands.txt
	@tail -n 3 commands.txt

arm: $(GENERATED)/$(PREFIX).c
	arm-none-eabi-gcc -std=c99 -Wall -Wextra -Werror -pedantic $(ARMFLAGS) -I$(GENERATED) -c $(GENERATED)/$(PREFIX).c -o $(PREFIX).arm.o
	arm-none-eabi-size $(PREFIX).arm.o

clean:
	rm -f ecu_loop commands.txt *.o
