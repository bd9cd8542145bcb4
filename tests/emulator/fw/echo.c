/* Echo firmware: echoes UART0 and UART1, drives the four motor outputs (OC3C, OC3A, OC4A, OC3B)
 * in fast PWM mode 14 at 400 Hz with 0.5 us ticks. Commands on UART0, echoed like any byte:
 *   0xA5 m lo hi   motor m (1-4) pulse = hi:lo microseconds
 *   0xA6 p         spend p percent of every 1 ms tick computing (to load the CPU) */
#include "fw.h"

UART(0)
UART(1)

static volatile uint16_t *const ocr[4] = { &OCR3C, &OCR3A, &OCR4A, &OCR3B };

static void pwm_init(void)
{
	DDRE |= _BV(PE3) | _BV(PE4) | _BV(PE5);
	DDRH |= _BV(PH3);
	ICR3 = 4999;
	ICR4 = 4999;
	TCCR3A = _BV(COM3A1) | _BV(COM3B1) | _BV(COM3C1) | _BV(WGM31);
	TCCR3B = _BV(WGM33) | _BV(WGM32) | _BV(CS31);
	TCCR4A = _BV(COM4A1) | _BV(WGM41);
	TCCR4B = _BV(WGM43) | _BV(WGM42) | _BV(CS41);
	for (uint8_t m = 0; m < 4; m++)
		*ocr[m] = (1000 + 100 * m) * 2 - 1;
}

int main(void)
{
	heartbeat_init();
	uart0_init();
	uart1_init();
	pwm_init();
	sei();
	uint8_t cmd[4], n = 0, load = 0;
	uint32_t last_tick = 0;
	for (;;) {
		int c;
		while ((c = uart0_get()) >= 0) {
			uart0_put(c);
			if (n == 0 && c != 0xA5 && c != 0xA6)
				continue;
			cmd[n++] = c;
			if (cmd[0] == 0xA6 && n == 2) {
				load = cmd[1] > 100 ? 100 : cmd[1];
				n = 0;
			} else if (n == 4) {
				if (cmd[1] >= 1 && cmd[1] <= 4)
					*ocr[cmd[1] - 1] = (cmd[2] | cmd[3] << 8) * 2 - 1;
				n = 0;
			}
		}
		while ((c = uart1_get()) >= 0)
			uart1_put(c);
		if (load && qh_tick_count != last_tick) {
			last_tick = qh_tick_count;
			volatile float x = 1.0f;
			while (TCNT0 < load * 249u / 100u)
				x = x * 1.0001f + 0.5f;
		}
		IDLE_UNLESS(!uart0_empty() || !uart1_empty());
	}
}
