/* Shared parts of the emulator's test firmwares: the qh_tick_count heartbeat, interrupt-driven
 * UART receive, polled transmit, and idle sleep between events, as the flight firmware does. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <stdint.h>

volatile uint32_t qh_tick_count;

/* Timer0 CTC: 16 MHz / 64 / 250 = 1 kHz. */
ISR(TIMER0_COMPA_vect)
{
	qh_tick_count++;
}

static void heartbeat_init(void)
{
	TCCR0A = _BV(WGM01);
	OCR0A = 249;
	TCCR0B = _BV(CS01) | _BV(CS00);
	TIMSK0 = _BV(OCIE0A);
}

#define RXN 128

/* 115200 8N1 with U2X (UBRR 16), receive into a ring from the RX interrupt. simavr computes the
 * byte time when UBRRnL is written, from the U2X bit at that moment: set U2X first. */
#define UART(n) \
	static volatile uint8_t rx##n[RXN], rx##n##_head, rx##n##_tail; \
	ISR(USART##n##_RX_vect) \
	{ \
		uint8_t c = UDR##n, h = (rx##n##_head + 1) % RXN; \
		if (h != rx##n##_tail) { \
			rx##n[rx##n##_head] = c; \
			rx##n##_head = h; \
		} \
	} \
	static void uart##n##_init(void) \
	{ \
		UCSR##n##A = _BV(U2X##n); \
		UBRR##n = 16; \
		UCSR##n##C = _BV(UCSZ##n##1) | _BV(UCSZ##n##0); \
		UCSR##n##B = _BV(RXEN##n) | _BV(TXEN##n) | _BV(RXCIE##n); \
	} \
	static int uart##n##_get(void) \
	{ \
		if (rx##n##_head == rx##n##_tail) \
			return -1; \
		uint8_t c = rx##n[rx##n##_tail]; \
		rx##n##_tail = (rx##n##_tail + 1) % RXN; \
		return c; \
	} \
	static int uart##n##_empty(void) \
	{ \
		return rx##n##_head == rx##n##_tail; \
	} \
	static void uart##n##_put(uint8_t c) \
	{ \
		while (!(UCSR##n##A & _BV(UDRE##n))) \
			; \
		UDR##n = c; \
	}

/* Sleep until the next interrupt unless there is work; checked with interrupts off so a byte
 * arriving between the check and the sleep still wakes us. */
#define IDLE_UNLESS(work) \
	do { \
		cli(); \
		if (!(work)) { \
			set_sleep_mode(SLEEP_MODE_IDLE); \
			sleep_enable(); \
			sei(); \
			sleep_cpu(); \
			sleep_disable(); \
		} \
		sei(); \
	} while (0)
