// A tidy table: one row per point, named columns with their units, written as
// CSV (RFC 4180 quoting) and described in the experiment's summary.json.
#pragma once

#include <filesystem>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace ppcm::experiments {

struct CsvColumn {
  std::string name;     // e.g. "force_N"; names carry their unit where they have one
  std::string unit;     // "N", "m", "rad", "N/m", "1" (dimensionless), "" (a label)
  std::string meaning;  // one line
};

using CsvCell = std::variant<double, long long, std::string>;

class CsvTable {
 public:
  CsvTable(std::string name, std::vector<CsvColumn> columns);

  const std::string& name() const { return name_; }  // file: <name>.csv
  const std::vector<CsvColumn>& columns() const { return columns_; }
  std::size_t rows() const { return rows_.size(); }
  const std::vector<CsvCell>& row(std::size_t i) const { return rows_[i]; }

  // Throws std::invalid_argument when the row has not one cell per column.
  void add(std::vector<CsvCell> cells);
  // The cell of row i in the column named `column` (throws if there is none).
  const CsvCell& at(std::size_t i, const std::string& column) const;
  double number(std::size_t i, const std::string& column) const;

  // Doubles with 17 significant digits (they read back exactly); NaN as empty.
  void write(const std::filesystem::path& file) const;
  nlohmann::ordered_json describe() const;  // {"file", "rows", "columns": [{name, unit, meaning}]}

 private:
  std::string name_;
  std::vector<CsvColumn> columns_;
  std::vector<std::vector<CsvCell>> rows_;
};

}  // namespace ppcm::experiments
