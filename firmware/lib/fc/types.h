// The typed records that flow through the pipeline, estimator -> controller -> mixer (the
// Crazyflie stabilizer's layout). The control path keeps the wire's integer units
// (protocol_gen.h: angle 1e-4 rad, rate 1e-3 rad/s, position 1e-3 m, velocity 1e-3 m/s, pulses
// in us): a HIL frame needs no per-sample scaling, and the scalings are folded into the gains
// once (Pid::configure), which keeps the 125 Hz cycle cheap on an FPU-less AVR.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

// Vehicle state, same field order as QH_HIL_STATE. Attitude is yaw-pitch-roll (3-2-1); p, q, r
// are body rates; position and velocity are in the N frame (North-East-Down: z is down).
struct State {
  int16_t roll, pitch, yaw;
  int16_t p, q, r;
  int16_t x, y, z;
  int16_t vx, vy, vz;
};

// What the vehicle is asked to do (by the host, the RC sticks or the trajectory table).
// Attitude mode uses roll, pitch, yaw, z; position mode x, y, z, yaw. collective_us != 0
// replaces the altitude loop by that collective pulse: the source has no altitude measurement
// (source onboard), so z cannot be held.
struct Setpoint {
  proto::Mode mode;
  int16_t x, y, z, yaw, roll, pitch;
  uint16_t collective_us;
};

// The attitude and altitude the inner loops track (from the setpoint or the position loops).
struct AttitudeTarget {
  int16_t roll, pitch, yaw, z;
};

// Paper Eq. 12 inputs, in us. ur, up, uy are moments about body x, y, z. uz is the collective as
// an absolute pulse width (the paper's UZ + PWMmin), so hover_us (1314) is a uz value as is.
struct Control {
  int16_t ur, up, uy, uz;
};

// ESC pulse per motor, paper numbering 1..4 (rear, right, left, front) at index 0..3.
struct Motors {
  uint16_t us[4];
};

// One loop's gains in SI units, as QH_GAINS carries them.
struct Gains {
  float kp, ki, kd, i_limit, out_limit;
};

// Link and timing counters reported in QH_TELEMETRY and DEBUG.
struct Counters {
  uint16_t hil_frames, rx_bad_crc, rx_bad_size, rx_bad_value, failsafe_count, tx_dropped;
  uint16_t rx_timeout;                // requests dropped because their bytes stopped mid-frame
  uint16_t lock_refused;              // writes refused by the config lock
  uint16_t rc_frames, rc_bad_frames;  // PPM frames accepted / rejected (ppm_decoder.h)
  uint16_t cycle_us, cycle_max_us;    // the control law's run time
  uint16_t loop_us;  // the main loop's period (MSP STATUS cycle_time, as MultiWii's)
  uint8_t last_seq;
};

}  // namespace fc
