#include "nirtrack/common/config.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

namespace nirtrack {
namespace {

struct Options {
    int domain = 0;
    double rate_hz = 20.0;
    std::string mode = "dense";
    bool enabled = false;
    std::vector<std::string> topics{"a"};
    void declare(ConfigSchema& s) {
        s.add("dds.domain_id", &domain, "domain", 0, 232);
        s.add("camera.rate_hz", &rate_hz, "rate", 0.1, 100.0);
        s.add("depth.mode", &mode, "mode", {"dense", "targeted"});
        s.add("depth.enabled", &enabled, "on");
        s.add("record.topics", &topics, "topics");
    }
};

std::string write_temp(const std::string& text) {
    char name[] = "/tmp/nirtrack_config_XXXXXX.yaml";
    int fd = mkstemps(name, 5);
    EXPECT_GE(fd, 0);
    close(fd);
    std::ofstream(name) << text;
    return name;
}

TEST(Config, DefaultsStayWhenKeysAreMissing) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    ASSERT_TRUE(load_config(s, "", {}));
    EXPECT_EQ(o.domain, 0);
    EXPECT_DOUBLE_EQ(o.rate_hz, 20.0);
}

TEST(Config, ReadsNestedKeysAndLists) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    const std::string path = write_temp(
        "dds:\n  domain_id: 7\ncamera:\n  rate_hz: 5\ndepth:\n  mode: targeted\n  enabled: true\n"
        "record:\n  topics: [nir/image, tracking/markers]\n");
    Status st = load_config(s, path, {});
    ASSERT_TRUE(st) << st.message();
    EXPECT_EQ(o.domain, 7);
    EXPECT_DOUBLE_EQ(o.rate_hz, 5.0);
    EXPECT_EQ(o.mode, "targeted");
    EXPECT_TRUE(o.enabled);
    EXPECT_EQ(o.topics, (std::vector<std::string>{"nir/image", "tracking/markers"}));
}

TEST(Config, UnknownKeyIsNamedWithFileLineAndSuggestion) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    const std::string path = write_temp("dds:\n  domian_id: 3\n");
    Status st = load_config(s, path, {});
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find(path + ":2: unknown key 'dds.domian_id'"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("did you mean 'dds.domain_id'"), std::string::npos) << st.message();
}

TEST(Config, OutOfRangeValueNamesKeyValueAndRange) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    const std::string path = write_temp("dds:\n  domain_id: 300\n");
    Status st = load_config(s, path, {});
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find(path + ":2: key 'dds.domain_id': 300 is outside [0, 232]"), std::string::npos)
        << st.message();
    EXPECT_EQ(o.domain, 0);
}

TEST(Config, WrongTypesAreRejected) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    EXPECT_FALSE(load_config(s, "", {"camera.rate_hz=fast"}));
    EXPECT_FALSE(load_config(s, "", {"depth.enabled=maybe"}));
    EXPECT_FALSE(load_config(s, "", {"depth.mode=sparse"}));
    EXPECT_FALSE(load_config(s, "", {"dds.domain_id=[1, 2]"}));
    EXPECT_FALSE(load_config(s, "", {"dds.domain_id=1.5"}));
    EXPECT_FALSE(load_config(s, "", {"no_equals_sign"}));
}

TEST(Config, AnOptionalNumberIsUnsetByItsWordAndCheckedWhenSet) {
    std::optional<double> gain;  // unset: the camera's
    std::optional<double> exposure = 50000.0;
    ConfigSchema s;
    s.add("camera.gain", &gain, "gain", 0.0, 100.0, "camera");
    s.add("camera.exposure_us", &exposure, "exposure", 1.0, 1e7, "camera");
    ASSERT_TRUE(load_config(s, "", {}));
    EXPECT_FALSE(gain.has_value());
    EXPECT_EQ(exposure, 50000.0);
    // --print-config shows the word for an unset value, and says it is allowed.
    const std::string described = s.describe();
    EXPECT_NE(described.find("gain: camera"), std::string::npos) << described;
    EXPECT_NE(described.find("number in [0, 100], or camera"), std::string::npos) << described;
    ASSERT_TRUE(load_config(s, "", {"camera.gain=12.5", "camera.exposure_us=camera"}));
    EXPECT_EQ(gain, 12.5);
    EXPECT_FALSE(exposure.has_value());
    Status st = load_config(s, "", {"camera.gain=400"});
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("400 is outside [0, 100]"), std::string::npos) << st.message();
    st = load_config(s, "", {"camera.gain=loud"});
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("'loud' is neither a number nor 'camera'"), std::string::npos)
        << st.message();
    EXPECT_FALSE(load_config(s, "", {"camera.gain=[1, 2]"}));
}

TEST(Config, SyntaxErrorNamesFileAndLine) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    const std::string path = write_temp("dds:\n  domain_id: [1,\n");
    Status st = load_config(s, path, {});
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find(path + ":"), std::string::npos);
    EXPECT_NE(st.message().find("YAML syntax error"), std::string::npos) << st.message();
}

TEST(Config, EmptyValueAndMissingFileAreErrors) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    Status st = load_config(s, write_temp("dds:\n  domain_id:\n"), {});
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("has no value"), std::string::npos) << st.message();
    st = load_config(s, "/nonexistent/x.yaml", {});
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("/nonexistent/x.yaml: cannot open"), std::string::npos);
}

TEST(Config, CommandLineOverridesFile) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    ASSERT_TRUE(load_config(s, write_temp("dds:\n  domain_id: 7\n"), {"dds.domain_id=9"}));
    EXPECT_EQ(o.domain, 9);
}

TEST(Config, DescribeListsEveryKeyWithDocAndDefault) {
    Options o;
    ConfigSchema s;
    o.declare(s);
    const std::string text = s.describe();
    EXPECT_NE(text.find("dds:\n  # domain (integer in [0, 232])\n  domain_id: 0"), std::string::npos) << text;
    EXPECT_NE(text.find("mode: dense"), std::string::npos);
    EXPECT_NE(text.find("topics: [a]"), std::string::npos);
    // The description is itself a valid config that changes nothing.
    Options o2;
    ConfigSchema s2;
    o2.declare(s2);
    ASSERT_TRUE(load_config(s2, write_temp(text), {}));
    EXPECT_EQ(o2.mode, "dense");
}

}  // namespace
}  // namespace nirtrack

namespace {
enum class Shade { kLight, kDark, kNone };
}  // namespace

TEST(Config, EnumOptionsReadAndShowTheirWords) {
    Shade shade = Shade::kDark;
    nirtrack::ConfigSchema s;
    s.add("look.shade", &shade, "how dark", {{"light", Shade::kLight}, {"dark", Shade::kDark}});
    EXPECT_NE(s.describe().find("shade: dark"), std::string::npos) << s.describe();
    EXPECT_NE(s.describe().find("(one of: light dark)"), std::string::npos);
    nirtrack::ConfigValues v;
    ASSERT_TRUE(nirtrack::parse_config_override("look.shade=light", v));
    ASSERT_TRUE(s.apply(v));
    EXPECT_EQ(shade, Shade::kLight);
    nirtrack::ConfigValues bad;
    ASSERT_TRUE(nirtrack::parse_config_override("look.shade=dim", bad));
    const nirtrack::Status st = s.apply(bad);
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("'dim' is not one of: light, dark"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("look.shade"), std::string::npos) << st.message();
    EXPECT_EQ(shade, Shade::kLight);
    nirtrack::ConfigValues list;
    ASSERT_TRUE(nirtrack::parse_config_override("look.shade=[light, dark]", list));
    EXPECT_FALSE(s.apply(list));
    // A value the words do not name shows as empty, never as another word.
    shade = Shade::kNone;
    EXPECT_NE(s.describe().find("shade: ''"), std::string::npos) << s.describe();
}
