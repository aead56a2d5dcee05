// The MCAP reader fuzz target's body (fuzz_mcap.cpp), shared by libFuzzer
// and the corpus regression test.
#pragma once

#include <cstddef>
#include <cstdint>

namespace nirtrack::record {
void fuzz_one_input(const uint8_t* data, size_t size);
}
