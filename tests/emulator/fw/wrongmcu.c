/* Built for the ATmega328P: the emulator must refuse it. */
#include <avr/io.h>

volatile unsigned long qh_tick_count;

int main(void)
{
	for (;;)
		qh_tick_count++;
}
