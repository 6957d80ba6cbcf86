// Algorithm registry and parameter parsing.
#include <gtest/gtest.h>

#include "penumbra/core/error.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {
namespace {

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Params, DefaultsAreFilledAndOverridesParsed) {
  const ConfiguredAlgorithm a = makeAlgorithm("hard", {{"bias", "2.5"}});
  EXPECT_DOUBLE_EQ(a.params.getFloat("bias"), 2.5);
  EXPECT_DOUBLE_EQ(a.params.getFloat("slope_bias"), 1.0);
  EXPECT_EQ(a.params.values().at("bias"), "2.5");
}

TEST(Params, BadValuesAndUnknownKeysAreClearErrors) {
  EXPECT_NE(errorOf([] { (void)makeAlgorithm("hard", {{"bais", "1"}}); }).find("unknown parameter"), std::string::npos);
  EXPECT_NE(errorOf([] { (void)makeAlgorithm("hard", {{"bias", "abc"}}); }).find("expected a number"), std::string::npos);
  EXPECT_NE(errorOf([] { (void)makeAlgorithm("hard", {{"bias", "-1"}}); }).find("out of range"), std::string::npos);
  EXPECT_NE(errorOf([] { (void)makeAlgorithm("hard", {{"bias", "nan"}}); }).find("expected a number"), std::string::npos);
  EXPECT_NE(errorOf([] { (void)makeAlgorithm("nope", {}); }).find("known: hard"), std::string::npos);
}

TEST(Params, RecordedValuesReadBackAsTheValuesUsed) {
  // Each parameter's recorded text (stats.json, a study cell's key) must parse back to
  // the value the run used: seeds 4000000001 and 4000000003 were both recorded as
  // "4e+09". Short values keep their usual text.
  struct Case {
    const char *algo, *key, *value, *recorded;
  };
  const Case cases[] = {
      {"afsm", "seed", "4000000001", "4000000001"},
      {"afsm", "seed", "4294967295", "4294967295"},
      {"afsm", "seed", "123456789", "123456789"},
      {"afsm", "triangle_chunk", "1e9", "1000000000"},
      {"afsm", "samples", "256", "256"},
      {"afsm", "grid_quantile", "0.005", "0.005"},
      {"hard", "bias", "2.5", "2.5"},
      {"hard", "bias", "0.1234567891", "0.12345678910000001"},  // 10 digits: 17 recorded (Python: %.17g)
      {"pcss", "min_variance", "1e-5", "1e-05"},
  };
  for (const Case& c : cases) {
    const ConfiguredAlgorithm a = makeAlgorithm(c.algo, {{c.key, c.value}});
    const std::string rec = a.params.values().at(c.key);
    EXPECT_EQ(rec, c.recorded) << c.algo << "." << c.key << "=" << c.value;
    const ConfiguredAlgorithm again = makeAlgorithm(c.algo, {{c.key, rec}});
    EXPECT_EQ(again.params.values().at(c.key), rec) << c.algo << "." << c.key;
    // (as a double: the seed is read so, beyond an int's range)
    EXPECT_EQ(again.params.getFloat(c.key), a.params.getFloat(c.key)) << c.key;
    EXPECT_EQ(a.params.getFloat(c.key), std::stod(c.value)) << c.key;
  }
  // The range message names the integer bounds in full.
  EXPECT_NE(errorOf([] { (void)makeAlgorithm("afsm", {{"seed", "-1"}}); }).find("[0, 4294967295]"), std::string::npos);
}

TEST(Params, AfsmLutAnglesMustBeEven) {
  // An odd count leaves the two sides of a shared edge without complementary rows,
  // and light through the umbra (afsm.cpp).
  const std::string e = errorOf([] { (void)makeAlgorithm("afsm", {{"lut_angles", "255"}}); });
  EXPECT_NE(e.find("lut_angles"), std::string::npos) << e;
  EXPECT_NE(e.find("must be even"), std::string::npos) << e;
  EXPECT_NO_THROW((void)makeAlgorithm("afsm", {{"lut_angles", "254"}}));
}

TEST(Params, EveryRegisteredAlgorithmDocumentsEveryParameter) {
  for (const AlgorithmInfo& a : algorithmRegistry()) {
    EXPECT_FALSE(a.summary.empty()) << a.name;
    EXPECT_FALSE(a.reference.empty()) << a.name;
    for (const ParamSpec& p : a.params) EXPECT_FALSE(p.help.empty()) << a.name << "." << p.key;
    EXPECT_NO_THROW((void)makeAlgorithm(a.name, {})) << a.name;  // defaults are valid
  }
}

}  // namespace
}  // namespace penumbra
