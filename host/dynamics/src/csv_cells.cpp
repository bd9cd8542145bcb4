#include "quadhil/csv_cells.hpp"

#include <charconv>
#include <cmath>

namespace quadhil {

void append_g(std::string& out, double v, int digits) {
  if (std::isnan(v)) {
    out += "nan";
    return;
  }
  char buf[32];
  // to_chars with a precision is printf's %.*g, correctly rounded like Python's format().
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, digits);
  out.append(buf, r.ptr);
}

void append_int(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace quadhil
