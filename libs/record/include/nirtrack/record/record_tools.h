// The file subcommands of nirtrack-record: `info` and `recover`.
#pragma once

namespace nirtrack::record {

// nirtrack-record info FILE [--json]
int run_info(int argc, char** argv);
// nirtrack-record recover FILE [--out FILE] [--compression lz4|zstd|none]
int run_recover(int argc, char** argv);

}  // namespace nirtrack::record
