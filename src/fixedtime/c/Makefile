# fixedtime C controllers: `make` builds the example (the paper's closed loop),
# `make run` runs it into example.csv, `make bench` builds the timing loop,
# `make lib` the static library libfixedtime_c.a to link into your own loop.
# -ffp-contract=off keeps a*b+c as two roundings (no fused multiply-add), as the
# Python simulator computes; it is a GCC/Clang flag: drop it for other compilers.
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Wpedantic -ffp-contract=off
LDLIBS = -lm
SRC = ft_ftnsm.c ft_anftsmc.c ft_ctc.c ft_step.c ft_twolink.c ft_linalg.c
HDR = ft.h ft_engine.h ft_laws.h ft_math.h ft_twolink.h ft_mcg.h ft_export.h

all: example

example: example.c $(SRC) $(HDR)
	$(CC) $(CFLAGS) -o $@ example.c $(SRC) $(LDLIBS)

bench: ft_bench.c $(SRC) $(HDR)
	$(CC) $(CFLAGS) -o $@ ft_bench.c $(SRC) $(LDLIBS)

lib: libfixedtime_c.a

libfixedtime_c.a: $(SRC) $(HDR)
	$(CC) $(CFLAGS) -c $(SRC)
	$(AR) rcs $@ $(SRC:.c=.o)

run: example
	./example example.csv

clean:
	rm -f example bench libfixedtime_c.a $(SRC:.c=.o) example.csv

.PHONY: all lib run clean
