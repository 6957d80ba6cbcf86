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
