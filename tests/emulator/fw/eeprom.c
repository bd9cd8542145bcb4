/* EEPROM firmware: on UART0,  'W' a_lo a_hi v  writes v at address a (replies 'w'),
 * 'R' a_lo a_hi  replies the byte at a. */
#include <avr/eeprom.h>

#include "fw.h"

UART(0)

static uint8_t next(void)
{
	int c;
	while ((c = uart0_get()) < 0)
		IDLE_UNLESS(!uart0_empty());
	return c;
}

int main(void)
{
	heartbeat_init();
	uart0_init();
	sei();
	for (;;) {
		uint8_t c = next();
		if (c == 'W' || c == 'R') {
			uint16_t a = next();
			a |= next() << 8;
			if (c == 'W') {
				eeprom_update_byte((uint8_t *)a, next());
				uart0_put('w');
			} else {
				uart0_put(eeprom_read_byte((const uint8_t *)a));
			}
		}
	}
}
