/* Fault firmware: prints "boot\n" with MCUSR, echoes UART0, and misbehaves on command:
 *   'C' stack overflow (unbounded recursion)   'H' cli; for (;;)
 *   'D' cli; sleep                             'W' watchdog reset
 *   'Z' call through a NULL pointer            'I' execute an invalid opcode */
#include "fw.h"

UART(0)

/* The watchdog stays on after a watchdog reset: turn it off before anything else runs. */
uint8_t reset_flags __attribute__((section(".noinit")));
void early(void) __attribute__((naked, used, section(".init3")));
void early(void)
{
	reset_flags = MCUSR;
	MCUSR = 0;
	wdt_disable();
}

static void print(const char *s)
{
	while (*s)
		uart0_put(*s++);
}

static uint8_t recurse(volatile uint8_t *p)
{
	volatile uint8_t frame[16];
	frame[0] = *p;
	return recurse(frame) + frame[0];
}

int main(void)
{
	heartbeat_init();
	uart0_init();
	sei();
	print(reset_flags & _BV(WDRF) ? "boot wdt\n" : "boot\n");
	for (;;) {
		int c;
		while ((c = uart0_get()) >= 0) {
			uart0_put(c);
			while (!(UCSR0A & _BV(TXC0)))
				;
			if (c == 'C') {
				volatile uint8_t seed = 1;
				recurse(&seed);
			} else if (c == 'H') {
				cli();
				for (;;)
					;
			} else if (c == 'D') {
				cli();
				sleep_enable();
				sleep_cpu();
			} else if (c == 'W') {
				wdt_enable(WDTO_15MS);
				for (;;)
					;
			} else if (c == 'Z') {
				void (*volatile null_fn)(void) = 0;
				null_fn();
			} else if (c == 'I') {
				__asm__ volatile(".word 0x0001");
			}
		}
		IDLE_UNLESS(!uart0_empty());
	}
}
