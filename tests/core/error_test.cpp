// InputError: what each kind says, and that it carries its parts for front ends.
#include <gtest/gtest.h>

#include "penumbra/core/error.h"

namespace penumbra {
namespace {

template <typename F>
InputError caught(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError thrown";
  return InputError("none");
}

TEST(InputError, EachKindFormatsOneLineWithoutCommandLineFlags) {
  const InputError file = caught([] { fileError("scene.json", "/lights/0/size", "must be > 0, got ", -1); });
  EXPECT_EQ(file.kind(), InputError::Kind::File);
  EXPECT_STREQ(file.what(), "scene.json: /lights/0/size: must be > 0, got -1");
  EXPECT_EQ(file.file(), "scene.json");
  EXPECT_EQ(file.where(), "/lights/0/size");
  EXPECT_EQ(file.problem(), "must be > 0, got -1");

  const InputError json = caught([] { fileError("scene.json", "3:14", "malformed JSON"); });
  EXPECT_STREQ(json.what(), "scene.json:3:14: malformed JSON");  // compiler style for line:column

  const InputError noPlace = caught([] { fileError("mesh.ply", "", "mesh file is empty"); });
  EXPECT_STREQ(noPlace.what(), "mesh.ply: mesh file is empty");

  const InputError option = caught([] { optionError("tile_size", 3, "must be in [4, 256]"); });
  EXPECT_EQ(option.kind(), InputError::Kind::Option);
  EXPECT_STREQ(option.what(), "tile_size=3: must be in [4, 256]");
  EXPECT_EQ(option.name(), "tile_size");
  EXPECT_EQ(option.value(), "3");

  const InputError param = caught([] { paramError("hard", "bias", -1, "out of range [0, 10000]"); });
  EXPECT_EQ(param.kind(), InputError::Kind::Parameter);
  EXPECT_STREQ(param.what(), "hard.bias=-1: out of range [0, 10000]");
  EXPECT_EQ(param.algorithm(), "hard");
  EXPECT_EQ(param.key(), "bias");
  EXPECT_EQ(param.name(), "hard.bias");

  const InputError general = caught([] { inputError("something ", 1, " is wrong"); });
  EXPECT_EQ(general.kind(), InputError::Kind::General);
  EXPECT_STREQ(general.what(), "something 1 is wrong");
}

}  // namespace
}  // namespace penumbra
