# The uavrig_ctrl library, its example (a replay tool) and the hardware-in-the-loop client.
#   make            libuavrig_ctrl.a, example, hil_client (double)
#   make FLOAT=1    the same computed in float
#   make CC=arm-linux-gnueabihf-gcc   cross-compile for a board
CC      ?= cc
CFLAGS  ?= -O2
CFLAGS  += -std=c99 -Wall -Wextra -pedantic
ifeq ($(FLOAT),1)
CFLAGS  += -DUAVRIG_CTRL_FLOAT
endif

.PHONY: all clean
all: libuavrig_ctrl.a example hil_client

uavrig_ctrl.o: uavrig_ctrl.c uavrig_ctrl.h uavrig_ctrl_dims.h uavrig_ctrl_data.h
	$(CC) $(CFLAGS) -c uavrig_ctrl.c -o $@

libuavrig_ctrl.a: uavrig_ctrl.o
	$(AR) rcs $@ $^

example: main.c sample_line.h libuavrig_ctrl.a
	$(CC) $(CFLAGS) main.c libuavrig_ctrl.a -o $@

hil_client: hil_client.c hil_controller.h libuavrig_ctrl.a
	$(CC) $(CFLAGS) -D_POSIX_C_SOURCE=200112L hil_client.c libuavrig_ctrl.a -o $@

clean:
	rm -f uavrig_ctrl.o libuavrig_ctrl.a example hil_client
