// The board's QH_TELEMETRY reply as the run log's firmware cells, for the native lockstep
// loop. Which payload fields make which column, and with which scale, comes from
// quadhil/loop/telemetry.py (its COLUMNS table, over protocol.toml's layout).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace quadhil {

struct TelemetryLayout {
  struct Field {
    std::size_t offset;  // in the payload, little-endian
    char type;           // struct code: B b H h I i
  };
  struct Column {
    std::vector<int> fields;  // summed
    double scale;             // SI per LSB; the column is the integer sum when not scaled
    bool scaled;
  };
  std::uint8_t id = 0;
  std::size_t size = 0;  // the payload's length
  std::vector<Field> fields;
  std::vector<Column> columns;
};

// Appends ",cell" per column for a payload of layout.size bytes.
void append_telemetry_cells(const TelemetryLayout& layout, const std::string& payload,
                            std::string& out);

}  // namespace quadhil
