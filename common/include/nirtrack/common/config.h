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
#include <type_traits>
#include <utility>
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
    // An enumeration: the config file, the command line and --print-config
    // use the words of `names`; the program reads the enum value.
    template <typename E, typename = std::enable_if_t<std::is_enum_v<E>>>
    void add(const std::string& key, E* target, std::string doc,
             const std::vector<std::pair<std::string, E>>& names) {
        std::vector<std::string> words;
        for (const auto& n : names) words.push_back(n.first);
        add_choice(
            key, std::move(doc), std::move(words),
            [target, names] {
                for (size_t i = 0; i < names.size(); ++i) {
                    if (names[i].second == *target) return static_cast<int>(i);
                }
                return -1;
            },
            [target, names](int i) { *target = names[static_cast<size_t>(i)].second; });
    }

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
    // `get`: the index of the current value in `words` (-1: none of them).
    void add_choice(const std::string& key, std::string doc, std::vector<std::string> words,
                    std::function<int()> get, std::function<void(int)> set);
    std::vector<Entry> entries_;
};

// Loads `path` (may be empty: defaults only) and `overrides` through `schema`.
Status load_config(const ConfigSchema& schema, const std::string& path,
                   const std::vector<std::string>& overrides);

}  // namespace nirtrack
