#include "quadhil/telemetry_cells.hpp"

#include "quadhil/csv_cells.hpp"

namespace quadhil {
namespace {

std::int64_t field_value(const TelemetryLayout::Field& f, const std::string& payload) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(payload.data()) + f.offset;
  switch (f.type) {
    case 'B':
      return p[0];
    case 'b':
      return static_cast<std::int8_t>(p[0]);
    case 'H':
      return static_cast<std::uint16_t>(p[0] | p[1] << 8);
    case 'h':
      return static_cast<std::int16_t>(p[0] | p[1] << 8);
    case 'I':
    case 'i': {
      const std::uint32_t u =
          static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
          static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
      return f.type == 'I' ? static_cast<std::int64_t>(u) : static_cast<std::int32_t>(u);
    }
  }
  return 0;  // quadhil/loop/native.py hands over integer fields only
}

}  // namespace

void append_telemetry_cells(const TelemetryLayout& layout, const std::string& payload,
                            std::string& out) {
  for (const auto& c : layout.columns) {
    std::int64_t sum = 0;
    for (int i : c.fields) sum += field_value(layout.fields[static_cast<std::size_t>(i)], payload);
    out += ',';
    if (c.scaled)
      append_g(out, static_cast<double>(sum) * c.scale, 6);
    else
      append_int(out, sum);
  }
}

}  // namespace quadhil
