#include "nirtrack/common/cli.h"

#include <gtest/gtest.h>

#include <sstream>

namespace nirtrack {
namespace {

struct Argv {
    std::vector<std::string> strings;
    std::vector<char*> pointers;
    explicit Argv(std::vector<std::string> s) : strings(std::move(s)) {
        for (auto& x : strings) pointers.push_back(x.data());
    }
    int argc() { return static_cast<int>(pointers.size()); }
    char** argv() { return pointers.data(); }
};

TEST(ArgParser, ParsesOptionsFlagsAndPositionals) {
    std::string topic, config;
    bool json = false;
    int count = 0;
    std::vector<std::string> sets;
    ArgParser p("tool", "does things");
    p.positional("TOPIC", &topic, "topic");
    p.option("--config", &config, "FILE", "config");
    p.option("--count", &count, "N", "count");
    p.flag("--json", &json, "json");
    p.alias_for_key("--domain", "dds.domain_id", &sets, "N", "domain");
    Argv a({"tool", "nir/image", "--config", "x.yaml", "--count=3", "--json", "--domain", "4"});
    std::ostringstream out, err;
    ASSERT_EQ(p.parse(a.argc(), a.argv(), out, err), ArgParser::Outcome::kRun) << err.str();
    EXPECT_EQ(topic, "nir/image");
    EXPECT_EQ(config, "x.yaml");
    EXPECT_EQ(count, 3);
    EXPECT_TRUE(json);
    EXPECT_EQ(sets, std::vector<std::string>{"dds.domain_id=4"});
}

TEST(ArgParser, HelpAndVersionExitOk) {
    ArgParser p("tool", "does things");
    bool json = false;
    p.flag("--json", &json, "print json");
    std::ostringstream out, err;
    Argv h({"tool", "--help"});
    EXPECT_EQ(p.parse(h.argc(), h.argv(), out, err), ArgParser::Outcome::kExitOk);
    EXPECT_NE(out.str().find("--json"), std::string::npos);
    EXPECT_NE(out.str().find("does things"), std::string::npos);
    Argv v({"tool", "--version"});
    EXPECT_EQ(p.parse(v.argc(), v.argv(), out, err), ArgParser::Outcome::kExitOk);
    EXPECT_NE(out.str().find(version_number()), std::string::npos);
}

TEST(ArgParser, ErrorsNameTheOption) {
    int count = 0;
    std::string topic;
    ArgParser p("tool", "x");
    p.option("--count", &count, "N", "count");
    p.positional("TOPIC", &topic, "topic");
    std::ostringstream out, err;
    Argv unknown({"tool", "t", "--bogus"});
    EXPECT_EQ(p.parse(unknown.argc(), unknown.argv(), out, err), ArgParser::Outcome::kExitError);
    EXPECT_NE(err.str().find("unknown option '--bogus'"), std::string::npos);
    Argv missing({"tool", "t", "--count"});
    EXPECT_EQ(p.parse(missing.argc(), missing.argv(), out, err), ArgParser::Outcome::kExitError);
    EXPECT_NE(err.str().find("--count needs a value"), std::string::npos);
    Argv bad({"tool", "t", "--count", "many"});
    EXPECT_EQ(p.parse(bad.argc(), bad.argv(), out, err), ArgParser::Outcome::kExitError);
    EXPECT_NE(err.str().find("'many' is not an integer"), std::string::npos);
    Argv none({"tool"});
    EXPECT_EQ(p.parse(none.argc(), none.argv(), out, err), ArgParser::Outcome::kExitError);
    EXPECT_NE(err.str().find("missing argument TOPIC"), std::string::npos);
}

}  // namespace
}  // namespace nirtrack
