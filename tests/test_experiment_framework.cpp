// The experiments' common parts: tables, the registry, the files written.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "csv_table.hpp"
#include "experiment.hpp"
#include "parallel.hpp"

using namespace ppcm::experiments;

TEST(CsvTable, WritesQuotedCellsAndReadsBackNumbersExactly) {
  CsvTable t("t", {{"label", "", "a name"}, {"force_N", "N", "a force"}, {"count", "1", "a count"}});
  t.add({std::string("a,\"b\""), 0.1, 3LL});
  t.add({std::string("plain"), std::numeric_limits<double>::quiet_NaN(), 4LL});
  EXPECT_THROW(t.add({1.0}), std::invalid_argument);
  const auto file = std::filesystem::temp_directory_path() / "ppcm_csv_table_test.csv";
  t.write(file);
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  // 0.1 with 17 digits reads back as the same double; NaN is an empty field.
  EXPECT_EQ(ss.str(), "label,force_N,count\n\"a,\"\"b\"\"\",0.10000000000000001,3\nplain,,4\n");
  EXPECT_EQ(std::stod("0.10000000000000001"), 0.1);
  EXPECT_DOUBLE_EQ(t.number(0, "force_N"), 0.1);
  EXPECT_THROW(t.number(0, "label"), std::invalid_argument);
  EXPECT_THROW(t.at(0, "missing"), std::invalid_argument);
  EXPECT_EQ(t.describe()["columns"][1]["unit"], "N");
  std::filesystem::remove(file);
}

TEST(ExperimentRegistry, NamesEveryExperimentOnceAndRefusesAnUnknownOne) {
  const std::vector<std::string> names = experiment_names();
  EXPECT_EQ(names, (std::vector<std::string>{"redundancy", "load-deflection", "variable-stiffness", "reconfiguration",
                                             "workspace", "convergence", "solvers"}));
  try {
    experiment_entry("loads");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'loads'"), std::string::npos);
  }
}

TEST(ParallelFor, VisitsEveryIndexOnceAndRethrows) {
  std::vector<int> hits(1000, 0);
  parallel_for(4, 1000, [&](long i) { ++hits[i]; });  // distinct elements: no race
  for (int h : hits) EXPECT_EQ(h, 1);
  EXPECT_THROW(parallel_for(3, 100, [](long i) { if (i == 57) throw std::runtime_error("57"); }), std::runtime_error);
}
