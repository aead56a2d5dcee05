// Runs the MCAP reader fuzz target over every file of the committed corpus
// (tests/fuzz/corpus/mcap): inputs the fuzzer once found interesting, or that
// crashed a reader before it was fixed, must keep passing through it.
//
//   fuzz_corpus_test [DIR]                 run the corpus (default: the committed one)
//   fuzz_corpus_test --make-seeds DIR      write the seed files the corpus started from
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "fuzz_mcap.h"
#include "nirtrack/record/message_codec.h"
#include "nirtrack/record/recorder.h"

namespace fs = std::filesystem;
using namespace nirtrack;
using namespace nirtrack::record;

namespace {

std::string g_dir = NIRTRACK_SOURCE_DIR "/tests/fuzz/corpus/mcap";

void make_seeds(const std::string& dir) {
    fs::create_directories(dir);
    const std::pair<const char*, Compression> kinds[] = {
        {"lz4", Compression::kLz4}, {"zstd", Compression::kZstd}, {"none", Compression::kNone}};
    for (const auto& [name, c] : kinds) {
        RecorderOptions ro;
        ro.file = (fs::path(dir) / (std::string("seed-") + name + ".mcap")).string();
        fs::remove(ro.file);
        ro.min_free_bytes = 0;
        ro.mcap.compression = c;
        ro.mcap.chunk_size = 1024;
        Recorder rec(ro);
        if (!rec.start()) return;
        SampleEncoder enc;
        for (int i = 0; i < 4; ++i) {
            std::vector<RecordItem> items;
            msg::Image im;
            im.header().stamp_ns(100 + i);
            im.header().seq(static_cast<uint64_t>(i));
            im.width_px(8);
            im.height_px(2);
            im.step_bytes(8);
            im.encoding("mono8");
            im.data().assign(16, static_cast<uint8_t>(i));
            enc.encode("nir/image", "stream", false, im, static_cast<uint64_t>(1000 + i), items);
            msg::MarkerArray ma;
            ma.header().stamp_ns(100 + i);
            msg::Marker m;
            m.id(1);
            m.depth_source(msg::DEPTH_FULL_3D);
            ma.markers().push_back(m);
            enc.encode("tracking/markers", "telemetry", false, ma, static_cast<uint64_t>(1000 + i), items);
            rec.submit(items);
        }
        (void)rec.stop();
        // A cut copy: what a crash leaves.
        std::ifstream in(ro.file, std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::ofstream cut((fs::path(dir) / (std::string("seed-") + name + "-cut.mcap")).string(),
                          std::ios::binary);
        cut.write(bytes.data(), static_cast<std::streamsize>(bytes.size() * 2 / 3));
    }
}

}  // namespace

TEST(FuzzCorpus, EveryInputIsReadWithoutCrashing) {
    ASSERT_TRUE(fs::is_directory(g_dir)) << g_dir;
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(g_dir)) {
        if (!e.is_regular_file()) continue;
        std::ifstream in(e.path(), std::ios::binary);
        std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        SCOPED_TRACE(e.path().string());
        fuzz_one_input(bytes.data(), bytes.size());
        ++n;
    }
    EXPECT_GE(n, 6u);  // at least the seeds
}

int main(int argc, char** argv) {
    ::testing::InitGoogleTest(&argc, argv);
    if (argc == 3 && std::string(argv[1]) == "--make-seeds") {
        make_seeds(argv[2]);
        return 0;
    }
    if (argc == 2) g_dir = argv[1];
    return RUN_ALL_TESTS();
}
