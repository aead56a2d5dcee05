// The fixture file: what it accepts, and errors that name the file, the
// tool and the field.
#include "nirtrack/tool/tool_definition.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

using namespace nirtrack::tool;

TEST(ToolDefinition, FixtureFileErrorsNameWhere) {
    const std::string path = ::testing::TempDir() + "/fixture.yaml";
    {
        std::ofstream f(path);
        f << "tools:\n  - name: probe\n    markers:\n      - {id: 0, position_mm: [0, 0, 0]}\n      - {id: "
             "1, position_mm: [1, 0]}\n";
    }
    auto r = load_tool_definitions(path);
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("probe"), std::string::npos);
    EXPECT_NE(r.message().find("markers[1]"), std::string::npos);
    {
        std::ofstream f(path);
        f << "tools:\n  - name: probe\n    markers:\n      - {id: 0, position_mm: [0, 0, 0]}\n"
             "      - {id: 1, position_mm: [8, 0, 0]}\n      - {id: 2, position_mm: [0, 8, 0]}\n";
    }
    r = load_tool_definitions(path);
    ASSERT_TRUE(r) << r.message();
    EXPECT_EQ((*r)[0].marker_ids.size(), 3u);
    EXPECT_FALSE(load_tool_definitions(path + ".missing"));
}

TEST(ToolDefinition, CollinearLayoutsAndBadFieldsAreRefused) {
    const std::string path = ::testing::TempDir() + "/fixture_bad.yaml";
    auto load_text = [&](const std::string& text) {
        std::ofstream(path) << text;
        return load_tool_definitions(path);
    };
    auto r = load_text(
        "tools:\n  - name: line\n    markers:\n      - {id: 0, position_mm: [0, 0, 0]}\n"
        "      - {id: 1, position_mm: [4, 0, 0]}\n      - {id: 2, position_mm: [8, 0, 0]}\n");
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("line"), std::string::npos);
    EXPECT_NE(r.message().find("collinear"), std::string::npos);
    r = load_text(
        "tools:\n  - name: twice\n    markers:\n      - {id: 3, position_mm: [0, 0, 0]}\n"
        "      - {id: 3, position_mm: [4, 0, 0]}\n      - {id: 2, position_mm: [0, 4, 0]}\n");
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("used twice"), std::string::npos);
    r = load_text(
        "tools:\n  - name: auto\n    match: auto\n    max_fit_rms_mm: 0.8\n    markers:\n"
        "      - {position_mm: [0, 0, 0]}\n      - {position_mm: [4, 0, 0]}\n      - {position_mm: [0, 4, "
        "0]}\n");
    ASSERT_TRUE(r) << r.message();
    EXPECT_TRUE((*r)[0].auto_match);
    EXPECT_TRUE((*r)[0].marker_ids.empty());
    EXPECT_DOUBLE_EQ((*r)[0].max_fit_rms_mm, 0.8);
    r = load_text("tools:\n  - name: neg\n    max_fit_rms_mm: -1\n    markers: []\n");
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("max_fit_rms_mm"), std::string::npos);
    r = load_text("tools:\n  - name: tol\n    layout_tolerance_mm: -0.1\n    markers: []\n");
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("tol): layout_tolerance_mm"), std::string::npos) << r.message();
}

// A layout placed by hand: its tolerance, and that as a share of the layout's size (the RMS
// distance of its markers from their centroid: 7.07 mm for this 10 x 10 mm square).
TEST(ToolDefinition, TheLayoutToleranceIsReadAndRelativeToTheLayoutsSize) {
    const std::string path = ::testing::TempDir() + "/fixture_tol.yaml";
    std::ofstream(path)
        << "tools:\n  - name: hand\n    match: auto\n    layout_tolerance_mm: 0.1\n    markers:\n"
           "      - {position_mm: [-5, -5, 0]}\n      - {position_mm: [5, -5, 0]}\n"
           "      - {position_mm: [-5, 5, 0]}\n      - {position_mm: [5, 5, 0]}\n";
    auto r = load_tool_definitions(path);
    ASSERT_TRUE(r) << r.message();
    EXPECT_DOUBLE_EQ((*r)[0].layout_tolerance_mm, 0.1);
    EXPECT_NEAR(relative_layout_tolerance((*r)[0]), 0.1 / std::sqrt(50.0), 1e-12);
    (*r)[0].layout_tolerance_mm = 0;
    EXPECT_EQ(relative_layout_tolerance((*r)[0]), 0.0);
}
