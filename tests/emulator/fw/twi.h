/* TWI master for the MPU-6050 tests (inline: each firmware uses a part). Each call returns 0 or
 * the TWSR status at which the transfer failed, so the tests see what the bus did.
 * simavr 1.6 keeps TWINT set when software writes 1 to it (its TWI vector is "sticky"), so
 * polling TWINT does not work there: every step waits for the TWI interrupt instead, as Wire
 * does. The handler clears TWIE, writing TWINT as 0 (which clears nothing), so that real
 * hardware, whose interrupt follows the TWINT level, does not re-enter it. */
#include <util/twi.h>

/* simavr 1.6 reports the address phase of SLA+W as a data byte (0x28 / 0x30, not 0x18 / 0x20). */
#define TWI_SLAW_ACKED(st) ((st) == TW_MT_SLA_ACK || (st) == TW_MT_DATA_ACK)

static volatile uint8_t twi_done;

ISR(TWI_vect)
{
	TWCR &= ~(_BV(TWIE) | _BV(TWINT));
	twi_done = 1;
}

static inline uint8_t twi_go(uint8_t bits)
{
	twi_done = 0;
	TWCR = bits | _BV(TWINT) | _BV(TWEN) | _BV(TWIE);
	while (!twi_done)
		;
	return TW_STATUS;
}

static inline void twi_init(void)
{
	TWSR = 0;
	TWBR = 12;		/* 400 kHz at 16 MHz (simavr ignores the rate: 9 us per byte) */
	TWCR = _BV(TWEN);
}

static inline uint8_t twi_start(uint8_t sla)
{
	twi_go(_BV(TWSTA));
	TWDR = sla;
	return twi_go(0);
}

static inline uint8_t twi_write(uint8_t b)
{
	TWDR = b;
	return twi_go(0);
}

static inline uint8_t twi_read(int ack)
{
	twi_go(ack ? _BV(TWEA) : 0);
	return TWDR;
}

static inline void twi_stop(void)
{
	TWCR = _BV(TWINT) | _BV(TWSTO) | _BV(TWEN);
}

/* Register pointer, then n bytes written with auto-increment. */
static inline uint8_t twi_write_regs(uint8_t addr, uint8_t reg, const uint8_t *v, uint8_t n)
{
	uint8_t st = twi_start(addr << 1);
	if (TWI_SLAW_ACKED(st)) {
		st = twi_write(reg);
		for (uint8_t i = 0; st == TW_MT_DATA_ACK && i < n; i++)
			st = twi_write(v[i]);
	}
	twi_stop();
	return st == TW_MT_DATA_ACK ? 0 : st;
}

/* n bytes from wherever the chip's register pointer is (SLA+R only). */
static inline uint8_t twi_read_here(uint8_t addr, uint8_t *buf, uint8_t n)
{
	uint8_t st = twi_start(addr << 1 | 1);
	if (st == TW_MR_SLA_ACK) {
		for (uint8_t i = 0; i < n; i++)
			buf[i] = twi_read(i + 1 < n);
		st = 0;
	}
	twi_stop();
	return st;
}

/* Register pointer, repeated start, n bytes: what every MPU-6050 driver does. */
static inline uint8_t twi_read_regs(uint8_t addr, uint8_t reg, uint8_t *buf, uint8_t n)
{
	uint8_t st = twi_start(addr << 1);
	if (TWI_SLAW_ACKED(st))
		st = twi_write(reg);
	if (st != TW_MT_DATA_ACK) {
		twi_stop();
		return st;
	}
	return twi_read_here(addr, buf, n);
}
