/* PPM decoder by Timer5 input capture on ICP5 (PL1, Mega pin 48), 0.5 us ticks. The capture edge
 * alternates, so every mark is timed as well as every channel. After each complete frame (eight
 * channels, then a gap over 3 ms) UART0 gets 0xA7 and eleven little-endian u16 tick counts: the
 * eight channels, the sync gap, the shortest and the longest of the frame's nine marks.
 * PL1's pull-up is on and PL7 toggles every 1 ms tick: port writes must not disturb the signal.
 * Commands on UART0: 'I' toggles 14-byte MPU-6050 reads at 250 Hz (bus and CPU load);
 * 'L' -> 'l' PINL; 'X' watchdog reset (the firmware starts over). */
#include "fw.h"
#include "twi.h"

UART(0)

#define SYNC_TICKS 6000		/* 3 ms */
#define WORDS 11

void early(void) __attribute__((naked, used, section(".init3")));
void early(void)
{
	MCUSR = 0;
	wdt_disable();		/* a watchdog reset leaves it running */
}

static uint16_t last_fall, ch[8], mark_min, mark_max;
static uint8_t nch;
static volatile uint16_t out[WORDS];
static volatile uint8_t ready;

ISR(TIMER5_CAPT_vect)
{
	uint16_t t = ICR5;
	if (TCCR5B & _BV(ICES5)) {		/* rising: a mark ended */
		uint16_t m = t - last_fall;
		if (m < mark_min)
			mark_min = m;
		if (m > mark_max)
			mark_max = m;
	} else {
		uint16_t d = t - last_fall;
		last_fall = t;
		if (d > SYNC_TICKS) {
			if (nch == 8) {
				for (uint8_t i = 0; i < 8; i++)
					out[i] = ch[i];
				out[8] = d;
				out[9] = mark_min;
				out[10] = mark_max;
				ready = 1;
			}
			nch = 0;
			mark_min = 0xFFFF;
			mark_max = 0;
		} else if (nch < 9) {
			if (nch < 8)
				ch[nch] = d;
			nch++;			/* a ninth channel spoils the frame */
		}
	}
	TCCR5B ^= _BV(ICES5);
	TIFR5 = _BV(ICF5);			/* an edge change may set the flag */
}

int main(void)
{
	heartbeat_init();
	uart0_init();
	twi_init();
	DDRL = _BV(PL7);
	PORTL = _BV(PL1);			/* pull-up on the receiver input */
	TCCR5A = 0;
	TCCR5B = _BV(CS51);			/* normal mode, clk/8, capture on the falling edge */
	TIMSK5 = _BV(ICIE5);
	sei();
	uint8_t imu = 0, b[14];
	uint32_t last = 0;
	for (;;) {
		int c;
		while ((c = uart0_get()) >= 0) {
			if (c == 'I') {
				imu = !imu;
			} else if (c == 'L') {
				uart0_put('l');
				uart0_put(PINL);
			} else if (c == 'X') {
				wdt_enable(WDTO_15MS);
				for (;;)
					;
			}
		}
		if (qh_tick_count != last) {
			last = qh_tick_count;
			PORTL ^= _BV(PL7);
			if (imu && last % 4 == 0)
				twi_read_regs(0x68, 0x3B, b, sizeof b);
		}
		if (ready) {
			uint16_t w[WORDS];
			cli();
			for (uint8_t i = 0; i < WORDS; i++)
				w[i] = out[i];
			ready = 0;
			sei();
			uart0_put(0xA7);
			for (uint8_t i = 0; i < WORDS; i++) {
				uart0_put(w[i] & 0xFF);
				uart0_put(w[i] >> 8);
			}
		}
		IDLE_UNLESS(ready || !uart0_empty() || qh_tick_count != last);
	}
}
