// Strict, documented configuration.
//
// Every service instance reads one YAML file plus command-line overrides
// (`--set key=value`). Keys are dotted paths into nested YAML maps
// ("dds.domain_id" is `dds: {domain_id: 3}`). A component declares its keys in
// a ConfigSchema, binding each to a member of its Options struct with a
// documentation string, a default (the member's value at declaration) and a
// range or set of allowed values. Loading then
//   - rejects unknown keys, naming the file, line and key (and the closest
//     known key, for typos);
//   - rejects values of the wrong type or out of range, naming file, line, key,
//     value and the accepted range;
//   - leaves keys that are not given at their defaults.
// The same schema prints a fully documented default file (`--print-config`),
// which is what docs/configuration.md describes.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack {

// Raw key/value pairs with where each came from ("tracker.yaml:12",
// "command line"), before they are checked against a schema.
struct ConfigValue {
    std::vector<std::string> items;  // one item for a scalar, any number for a list
    bool is_list = false;
    std::string origin;
};
using ConfigValues = std::map<std::string, ConfigValue>;

// Reads a YAML file into flat dotted keys. Errors name the file and line.
Status read_config_file(const std::string& path, ConfigValues& values);
// Parses "key=value" (value may be a YAML flow list "[a, b]"); later calls
// override earlier values and file values.
Status parse_config_override(const std::string& assignment, ConfigValues& values);

class ConfigSchema {
public:
    // Each add_* binds `key` to `*target`; the current value of *target is the
    // default. Ranges are inclusive.
    void add(const std::string& key, bool* target, std::string doc);
    void add(const std::string& key, int64_t* target, std::string doc, int64_t min, int64_t max);
    void add(const std::string& key, int* target, std::string doc, int min, int max);
    void add(const std::string& key, uint32_t* target, std::string doc, uint32_t min, uint32_t max);
    void add(const std::string& key, double* target, std::string doc, double min, double max);
    // A number that may be left unset: the word `unset_word` (e.g. "camera",
    // meaning "whatever the camera has") sets it to nullopt.
    void add(const std::string& key, std::optional<double>* target, std::string doc, double min, double max,
             const std::string& unset_word);
    void add(const std::string& key, std::string* target, std::string doc,
             std::vector<std::string> allowed = {});
    void add(const std::string& key, std::vector<std::string>* target, std::string doc);

    // Applies `values`; the first unknown key or bad value is an error and the
    // targets of keys not yet applied keep their defaults.
    Status apply(const ConfigValues& values) const;

    // A YAML document with every key, its current value, and its documentation
    // (and the default, where it differs) as comments.
    std::string describe() const;

    bool has_key(const std::string& key) const;
    std::vector<std::string> keys() const;

private:
    struct Entry {
        std::string key;
        std::string doc;
        std::string type_text;     // "integer in [0, 232]", ...
        std::string default_text;  // YAML text of the default
        bool is_list = false;
        std::function<std::string()> show;  // YAML text of the current value
        std::function<Status(const std::vector<std::string>&)> assign;
    };
    void add_entry(Entry entry);
    std::vector<Entry> entries_;
};

// Loads `path` (may be empty: defaults only) and `overrides` through `schema`.
Status load_config(const ConfigSchema& schema, const std::string& path,
                   const std::vector<std::string>& overrides);

}  // namespace nirtrack
