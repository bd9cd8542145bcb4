// Run-log cells as the Python run log writes them (quadhil/loop/runlog.py): floats to 6
// significant digits ("%.6g"), the row's time to 10, integers in full, NaN always as "nan"
// (Python drops the sign of a NaN, C would print "-nan").
#pragma once

#include <cstdint>
#include <string>

namespace quadhil {

void append_g(std::string& out, double v, int digits);
void append_int(std::string& out, std::int64_t v);

}  // namespace quadhil
