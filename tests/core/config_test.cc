#include "bodyslam/core/config.h"

#include <fstream>

#include "bodyslam/core/file_util.h"
#include "support/test_support.h"

namespace bodyslam {
namespace {
namespace fs = std::filesystem;

struct LossOptions {
  double lambda1 = 10.0;
  double lambda2 = 1.0;
  std::string rotation = "chordal";
  void Visit(OptionVisitor& v) {
    v.Field("lambda1", lambda1, "Image-cycle weight.");
    v.Field("lambda2", lambda2, "Pose-cycle weight.");
    v.Choice("rotation", rotation, {"chordal", "quaternion"}, "Rotation loss.");
  }
  void Check() const {
    CheckOption(lambda1 >= 0, "lambda1", "must be >= 0");
    CheckOption(lambda2 >= 0, "lambda2", "must be >= 0");
  }
};

enum class Mode { kFast, kExact };
constexpr EnumName<Mode> kModeNames[] = {{"fast", Mode::kFast}, {"exact", Mode::kExact}};

struct ModeOptions {
  Mode mode = Mode::kExact;
  void Visit(OptionVisitor& v) { v.Enum("mode", mode, kModeNames, "Speed or exactness."); }
  void Check() const {}
};

struct RenamedOptions {
  Mode mode = Mode::kExact;
  void Visit(OptionVisitor& v) {
    v.Enum("mode", mode, kModeNames, "Speed or exactness.");
    v.Retired("fast", "mode: fast replaces fast: true");
  }
  void Check() const {}
};

struct DataOptions {
  std::vector<fs::path> train;
  fs::path checkpoint;
  int crop = 128;
  std::vector<int> sizes = {1, 2};
  bool augment = false;
  void Visit(OptionVisitor& v) {
    v.Field("train", train, "Training sequences.");
    v.Field("checkpoint", checkpoint, "A path.");
    v.Field("crop", crop, "Crop size.");
    v.Field("sizes", sizes, "Some ints.");
    v.Field("augment", augment, "Augment.");
  }
  void Check() const { CheckOption(crop > 0, "crop", "must be > 0"); }
};

struct RootOptions {
  DataOptions data;
  LossOptions loss;
  std::string name = "run";
  void Visit(OptionVisitor& v) {
    v.Section("data", data, "Data.");
    v.Section("loss", loss, "Losses.");
    v.Field("name", name, "Name.");
  }
  void Check() const {
    CheckSection("data", data);
    CheckSection("loss", loss);
  }
};

// Runs `f`, expecting a ConfigError; returns it.
template <typename F>
ConfigError ExpectConfigError(F f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return ConfigError("", "");
}

TEST(Config, DefaultsWhenEmpty) {
  const auto o = LoadOptions<RootOptions>(ConfigSource());
  EXPECT_EQ(o.data.crop, 128);
  EXPECT_DOUBLE_EQ(o.loss.lambda1, 10.0);
  EXPECT_EQ(o.name, "run");
}

TEST(Config, ReadsFileAndResolvesPathsAgainstItsFolder) {
  const fs::path dir = testing::TempDir();
  fs::create_directories(dir / "cfg");
  WriteFileAtomic(dir / "cfg" / "a.yaml",
                  "data:\n  train: [seqA, /abs/seqB]\n  checkpoint: ../ck.pt\n  crop: 64\n"
                  "loss:\n  lambda2: 0.5\n  rotation: quaternion\n");
  const auto o = LoadOptions<RootOptions>(ConfigSource::FromFile(dir / "cfg" / "a.yaml"));
  ASSERT_EQ(o.data.train.size(), 2u);
  EXPECT_EQ(o.data.train[0], (fs::absolute(dir) / "cfg" / "seqA").lexically_normal());
  EXPECT_EQ(o.data.train[1], fs::path("/abs/seqB"));
  EXPECT_EQ(o.data.checkpoint, (fs::absolute(dir) / "ck.pt").lexically_normal());
  EXPECT_EQ(o.data.crop, 64);
  EXPECT_DOUBLE_EQ(o.loss.lambda2, 0.5);
  EXPECT_EQ(o.loss.rotation, "quaternion");
}

TEST(Config, OverridesWinAndResolveAgainstCwd) {
  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "a.yaml", "loss:\n  lambda2: 0.5\n");
  ConfigSource source = ConfigSource::FromFile(dir / "a.yaml");
  source.ApplyOverride("loss.lambda2=2");
  source.ApplyOverride("data.train=[x, y, z]");
  source.ApplyOverride("data.checkpoint=rel/ck.pt");
  source.ApplyOverride("data.sizes=[4,5,6]");
  source.ApplyOverride("name=hello world");
  source.ApplyOverride("data.augment=true");
  const auto o = LoadOptions<RootOptions>(source);
  EXPECT_DOUBLE_EQ(o.loss.lambda2, 2.0);
  ASSERT_EQ(o.data.train.size(), 3u);
  EXPECT_EQ(o.data.train[2], (fs::current_path() / "z").lexically_normal());
  EXPECT_EQ(o.data.checkpoint, (fs::current_path() / "rel/ck.pt").lexically_normal());
  EXPECT_EQ(o.data.sizes, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(o.name, "hello world");
  EXPECT_TRUE(o.data.augment);
}

TEST(Config, UnknownKeyNamesFullPathAndLine) {
  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "a.yaml", "loss:\n  lambda1: 1\n  lambda3: 0.5\n");
  const auto e =
      ExpectConfigError([&] { LoadOptions<RootOptions>(ConfigSource::FromFile(dir / "a.yaml")); });
  EXPECT_EQ(e.key(), "loss.lambda3");
  EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("did you mean 'loss.lambda1'"), std::string::npos)
      << e.what();
  EXPECT_NE(e.where().find("a.yaml:3"), std::string::npos) << e.where();
}

TEST(Config, UnknownSectionAndOverrideKey) {
  ConfigSource source;
  source.ApplyOverride("lose.lambda2=1");
  const auto e = ExpectConfigError([&] { LoadOptions<RootOptions>(source); });
  EXPECT_EQ(e.key(), "lose");
  EXPECT_NE(e.where().find("--set lose.lambda2=1"), std::string::npos) << e.where();
}

TEST(Config, WrongTypesNameKeyAndOrigin) {
  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "a.yaml", "data:\n  crop: 12.5\n");
  auto e =
      ExpectConfigError([&] { LoadOptions<RootOptions>(ConfigSource::FromFile(dir / "a.yaml")); });
  EXPECT_EQ(e.key(), "data.crop");
  EXPECT_NE(std::string(e.what()).find("expected an integer, got '12.5'"), std::string::npos)
      << e.what();
  EXPECT_NE(e.where().find("a.yaml:2"), std::string::npos);

  ConfigSource s2;
  s2.ApplyOverride("loss.lambda1=abc");
  e = ExpectConfigError([&] { LoadOptions<RootOptions>(s2); });
  EXPECT_EQ(e.key(), "loss.lambda1");
  EXPECT_NE(std::string(e.what()).find("expected a number"), std::string::npos) << e.what();
  EXPECT_NE(e.where().find("--set loss.lambda1=abc"), std::string::npos);

  ConfigSource s3;
  s3.ApplyOverride("data.augment=maybe");
  e = ExpectConfigError([&] { LoadOptions<RootOptions>(s3); });
  EXPECT_EQ(e.key(), "data.augment");

  ConfigSource s4;
  s4.ApplyOverride("loss=3");
  e = ExpectConfigError([&] { LoadOptions<RootOptions>(s4); });
  EXPECT_EQ(e.key(), "loss");
  EXPECT_NE(std::string(e.what()).find("section"), std::string::npos) << e.what();
}

TEST(Config, BadListsAreErrors) {
  ConfigSource s;
  s.ApplyOverride("data.sizes=[1, two, 3]");
  auto e = ExpectConfigError([&] { LoadOptions<RootOptions>(s); });
  EXPECT_EQ(e.key(), "data.sizes[1]");
  EXPECT_NE(std::string(e.what()).find("expected an integer, got 'two'"), std::string::npos);

  ConfigSource s2;
  s2.ApplyOverride("data.train={a: 1}");
  e = ExpectConfigError([&] { LoadOptions<RootOptions>(s2); });
  EXPECT_EQ(e.key(), "data.train");
  EXPECT_NE(std::string(e.what()).find("expected a list"), std::string::npos) << e.what();

  ConfigSource s3;
  EXPECT_THROW(s3.ApplyOverride("data.sizes=[1, 2"), UsageError);  // unclosed list
}

TEST(Config, ChoiceAndCheckErrors) {
  ConfigSource s;
  s.ApplyOverride("loss.rotation=euler");
  auto e = ExpectConfigError([&] { LoadOptions<RootOptions>(s); });
  EXPECT_EQ(e.key(), "loss.rotation");
  EXPECT_NE(std::string(e.what()).find("chordal|quaternion"), std::string::npos);

  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "a.yaml", "loss:\n  lambda2: -1\n");
  e = ExpectConfigError([&] { LoadOptions<RootOptions>(ConfigSource::FromFile(dir / "a.yaml")); });
  EXPECT_EQ(e.key(), "loss.lambda2");
  EXPECT_NE(std::string(e.what()).find("must be >= 0"), std::string::npos);
  EXPECT_NE(e.where().find("a.yaml:2"), std::string::npos) << e.where();
}

TEST(Config, EnumsAreReadAndWrittenByTheirNames) {
  EXPECT_EQ(LoadOptions<ModeOptions>(ConfigSource::FromString("mode: fast\n")).mode, Mode::kFast);
  EXPECT_EQ(LoadOptions<ModeOptions>(ConfigSource::FromString("mode: exact\n")).mode, Mode::kExact);
  ConfigSource none;
  EXPECT_EQ(LoadOptions<ModeOptions>(none).mode, Mode::kExact);  // the default stays
  const ConfigError e = ExpectConfigError(
      [] { LoadOptions<ModeOptions>(ConfigSource::FromString("mode: quick\n")); });
  EXPECT_EQ(e.key(), "mode");
  EXPECT_NE(std::string(e.what()).find("fast|exact"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("quick"), std::string::npos) << e.what();
  // Written by name (with the allowed names in the documented form), read back to the value.
  ModeOptions fast;
  fast.mode = Mode::kFast;
  const std::string yaml = ToYaml(fast);
  EXPECT_NE(yaml.find("fast"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("[fast|exact]"), std::string::npos) << yaml;
  EXPECT_EQ(LoadOptions<ModeOptions>(ConfigSource::FromString(yaml)).mode, Mode::kFast);
  EXPECT_EQ(std::string(NameOf(Mode::kExact, kModeNames)), "exact");
  EXPECT_EQ(ValueOf("fast", kModeNames, "mode"), Mode::kFast);
  EXPECT_THROW(ValueOf("quick", kModeNames, "mode"), ConfigError);
}

TEST(Config, ARetiredKeySaysWhatReplacedIt) {
  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "old.yaml", "mode: exact\nfast: true\n");
  const ConfigError e = ExpectConfigError(
      [&] { LoadOptions<RenamedOptions>(ConfigSource::FromFile(dir / "old.yaml")); });
  EXPECT_EQ(e.key(), "fast");
  EXPECT_NE(std::string(e.what()).find("mode: fast replaces fast: true"), std::string::npos)
      << e.what();
  EXPECT_NE(e.where().find("old.yaml:2"), std::string::npos) << e.where();
  // Without the key the options read as usual, and the written config does not list it.
  EXPECT_EQ(LoadOptions<RenamedOptions>(ConfigSource::FromString("mode: fast\n")).mode,
            Mode::kFast);
  EXPECT_EQ(ToYaml(RenamedOptions{}).find("fast:"), std::string::npos) << ToYaml(RenamedOptions{});
}

TEST(Config, MalformedOverrides) {
  ConfigSource s;
  EXPECT_THROW(s.ApplyOverride("novalue"), UsageError);
  EXPECT_THROW(s.ApplyOverride("=3"), UsageError);
  EXPECT_THROW(s.ApplyOverride("a..b=3"), UsageError);
  EXPECT_THROW(s.ApplyOverride("a.b="), UsageError);
  s.ApplyOverride("name=x");
  EXPECT_THROW(s.ApplyOverride("name.sub=3"), UsageError);  // name is a value, not a section
}

TEST(Config, YamlSyntaxErrorNamesFileAndLine) {
  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "bad.yaml", "loss:\n  lambda1: [1, 2\n");
  try {
    ConfigSource::FromFile(dir / "bad.yaml");
    FAIL() << "expected a UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("YAML syntax error"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ConfigSource::FromFile(dir / "missing.yaml"), UsageError);
}

TEST(Config, ResolvedYamlRoundTrips) {
  ConfigSource s;
  s.ApplyOverride("data.train=[a, 'b c', 'yes', '1.5']");
  s.ApplyOverride("loss.lambda1=0.1");
  s.ApplyOverride("name='#hash: colon'");
  const auto o = LoadOptions<RootOptions>(s);
  const std::string yaml = ToYaml(o);
  EXPECT_NE(yaml.find("# Pose-cycle weight."), std::string::npos) << yaml;
  const auto back = LoadOptions<RootOptions>(ConfigSource::FromString(yaml));
  EXPECT_EQ(back.data.train, o.data.train);
  EXPECT_EQ(back.loss.lambda1, o.loss.lambda1);
  EXPECT_EQ(back.name, "#hash: colon");
  EXPECT_EQ(ToYaml(back), yaml);
}

TEST(Config, WriteResolvedConfig) {
  const fs::path dir = testing::TempDir();
  RootOptions o;
  o.loss.lambda2 = 0.25;
  WriteResolvedConfig(dir / "out", o);
  const auto back = LoadOptions<RootOptions>(ConfigSource::FromFile(dir / "out" / "config.yaml"));
  EXPECT_DOUBLE_EQ(back.loss.lambda2, 0.25);
}

}  // namespace
}  // namespace bodyslam
