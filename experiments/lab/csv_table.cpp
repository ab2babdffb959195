#include "csv_table.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace ppcm::experiments {

CsvTable::CsvTable(std::string name, std::vector<CsvColumn> columns)
    : name_(std::move(name)), columns_(std::move(columns)) {}

void CsvTable::add(std::vector<CsvCell> cells) {
  if (cells.size() != columns_.size())
    throw std::invalid_argument("table " + name_ + ": a row of " + std::to_string(cells.size()) + " cells for " +
                                std::to_string(columns_.size()) + " columns");
  rows_.push_back(std::move(cells));
}

const CsvCell& CsvTable::at(std::size_t i, const std::string& column) const {
  for (std::size_t c = 0; c < columns_.size(); ++c)
    if (columns_[c].name == column) return rows_.at(i)[c];
  throw std::invalid_argument("table " + name_ + " has no column " + column);
}

double CsvTable::number(std::size_t i, const std::string& column) const {
  const CsvCell& cell = at(i, column);
  if (const double* d = std::get_if<double>(&cell)) return *d;
  if (const long long* n = std::get_if<long long>(&cell)) return static_cast<double>(*n);
  throw std::invalid_argument("table " + name_ + ", column " + column + " is not a number");
}

namespace {
std::string quoted(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string text(const CsvCell& cell) {
  if (const double* d = std::get_if<double>(&cell)) {
    if (!std::isfinite(*d)) return "";  // pandas and numpy read an empty field as NaN
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", *d);
    return buf;
  }
  if (const long long* n = std::get_if<long long>(&cell)) return std::to_string(*n);
  return quoted(std::get<std::string>(cell));
}
}  // namespace

void CsvTable::write(const std::filesystem::path& file) const {
  std::ofstream out(file);
  if (!out) throw std::runtime_error("cannot write " + file.string());
  for (std::size_t c = 0; c < columns_.size(); ++c) out << (c ? "," : "") << quoted(columns_[c].name);
  out << '\n';
  for (const auto& row : rows_) {
    for (std::size_t c = 0; c < row.size(); ++c) out << (c ? "," : "") << text(row[c]);
    out << '\n';
  }
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

nlohmann::ordered_json CsvTable::describe() const {
  nlohmann::ordered_json cols = nlohmann::ordered_json::array();
  for (const CsvColumn& c : columns_) cols.push_back({{"name", c.name}, {"unit", c.unit}, {"meaning", c.meaning}});
  return {{"file", name_ + ".csv"}, {"rows", rows_.size()}, {"columns", cols}};
}

}  // namespace ppcm::experiments
