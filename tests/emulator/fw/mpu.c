/* I2C register access on command, for the MPU-6050 model's tests. UART0 in / out:
 *   'W' addr reg n v[n]  write n bytes from reg      -> 'w' status
 *   'R' addr reg n       read n bytes from reg       -> 'r' status n data[n]
 *   'Q' addr n           read n bytes, no pointer    -> 'q' status n data[n]
 *   'B' k                k bursts of 0x3B..0x48 at 0x68, back to back -> 'b' k (status data[14])[k]
 * status 0 is success, else the TWSR value where the transfer failed; data is zero on failure. */
#include "fw.h"
#include "twi.h"

UART(0)

#define MAXN 32

static uint8_t getc0(void)
{
	int c;
	while ((c = uart0_get()) < 0)
		IDLE_UNLESS(!uart0_empty());
	return c;
}

static void reply(uint8_t tag, uint8_t st, uint8_t n, const uint8_t *d)
{
	uart0_put(tag);
	uart0_put(st);
	uart0_put(n);
	for (uint8_t i = 0; i < n; i++)
		uart0_put(d[i]);
}

int main(void)
{
	heartbeat_init();
	uart0_init();
	twi_init();
	sei();
	for (;;) {
		uint8_t buf[MAXN] = { 0 }, cmd = getc0(), addr, reg, n, st;
		if (cmd == 'W') {
			addr = getc0();
			reg = getc0();
			n = getc0() % (MAXN + 1);
			for (uint8_t i = 0; i < n; i++)
				buf[i] = getc0();
			uart0_put('w');
			uart0_put(twi_write_regs(addr, reg, buf, n));
		} else if (cmd == 'R') {
			addr = getc0();
			reg = getc0();
			n = getc0() % (MAXN + 1);
			st = twi_read_regs(addr, reg, buf, n);
			reply('r', st, n, buf);
		} else if (cmd == 'Q') {
			addr = getc0();
			n = getc0() % (MAXN + 1);
			st = twi_read_here(addr, buf, n);
			reply('q', st, n, buf);
		} else if (cmd == 'B') {
			uint8_t k = getc0(), burst[8][15];
			k = k > 8 ? 8 : k;
			for (uint8_t i = 0; i < k; i++)
				burst[i][0] = twi_read_regs(0x68, 0x3B, &burst[i][1], 14);
			uart0_put('b');
			uart0_put(k);
			for (uint8_t i = 0; i < k; i++)
				for (uint8_t j = 0; j < 15; j++)
					uart0_put(burst[i][j]);
		}
	}
}
