// The sensors' I2C bus (TWI 0), interrupt-driven, in place of Arduino's Wire: Wire waits in a
// loop while the hardware clocks each byte (~0.5 ms for the MPU-6050's 14-byte sample at
// 400 kHz, four times a HIL period), this starts a transfer and returns, its interrupt steps
// the transfer byte by byte, and the caller collects the result on a later tick. A transfer
// is a write of n_out bytes and/or, after a repeated start, a read of n_in bytes: a register
// write, a register read, or a command.
#pragma once
#include <stdint.h>

namespace twi {

enum class Result : uint8_t { busy, done, nack, bus_error };

void begin(uint32_t clock_hz);
// False if a transfer is in progress. out and in must stay valid until it completes.
bool start(uint8_t address, const uint8_t* out, uint8_t n_out, uint8_t* in, uint8_t n_in);
bool idle();
// Waits for the transfer in progress, if any, and returns its result: bounded (one not done
// within ~5 ms is aborted and reported as bus_error), never a hang.
Result wait();
// Start and wait, for boot-time probing and the rare slow command: bounded (a transfer not done
// within ~5 ms is aborted and reported as bus_error), never a hang.
Result transfer(uint8_t address, const uint8_t* out, uint8_t n_out, uint8_t* in, uint8_t n_in);

}  // namespace twi
