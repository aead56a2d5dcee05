#include "nirtrack/common/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace nirtrack {

namespace {

std::string origin_of(const std::string& path, const YAML::Node& node) {
    const YAML::Mark mark = node.Mark();
    if (mark.line < 0) return path;
    return path + ":" + std::to_string(mark.line + 1);
}

Status flatten(const std::string& path, const YAML::Node& node, const std::string& prefix,
               ConfigValues& values) {
    if (node.IsMap()) {
        for (const auto& kv : node) {
            if (!kv.first.IsScalar()) {
                return Status::error(origin_of(path, kv.first) + ": keys must be plain names");
            }
            const std::string name = kv.first.Scalar();
            const std::string key = prefix.empty() ? name : prefix + "." + name;
            if (name.empty() || name.find('.') != std::string::npos) {
                return Status::error(origin_of(path, kv.first) + ": bad key '" + key +
                                     "' (write nested maps, not dotted keys)");
            }
            if (values.count(key)) {
                return Status::error(origin_of(path, kv.first) + ": key '" + key + "' given twice");
            }
            Status s = flatten(path, kv.second, key, values);
            if (!s) return s;
        }
        return Status::ok();
    }
    ConfigValue value;
    value.origin = origin_of(path, node);
    if (node.IsScalar()) {
        value.items.push_back(node.Scalar());
    } else if (node.IsSequence()) {
        value.is_list = true;
        for (const auto& item : node) {
            if (!item.IsScalar()) {
                return Status::error(origin_of(path, item) + ": key '" + prefix +
                                     "': list items must be plain values");
            }
            value.items.push_back(item.Scalar());
        }
    } else if (node.IsNull()) {
        return Status::error(value.origin + ": key '" + prefix + "' has no value");
    } else {
        return Status::error(value.origin + ": key '" + prefix + "' has an unsupported value");
    }
    values[prefix] = std::move(value);
    return Status::ok();
}

// Levenshtein distance, for "did you mean" hints.
size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<size_t> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        size_t diagonal = row[0];
        row[0] = i;
        for (size_t j = 1; j <= b.size(); ++j) {
            const size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
            diagonal = up;
        }
    }
    return row[b.size()];
}

Status scalar_only(const std::vector<std::string>& items) {
    if (items.size() != 1) return Status::error("expected a single value, got a list");
    return Status::ok();
}

bool parse_int(const std::string& text, int64_t& out) {
    if (text.empty()) return false;
    errno = 0;
    char* end = nullptr;
    const long long v = std::strtoll(text.c_str(), &end, 0);
    if (errno != 0 || *end != '\0') return false;
    out = v;
    return true;
}

bool parse_double(const std::string& text, double& out) {
    if (text.empty()) return false;
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (errno != 0 || *end != '\0' || !std::isfinite(v)) return false;
    out = v;
    return true;
}

std::string quote_yaml(const std::string& s) {
    if (s.empty()) return "\"\"";
    const bool plain = std::all_of(s.begin(), s.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == '/';
    });
    if (plain && s != "true" && s != "false" && s != "null") return s;
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
    }
    return out + "\"";
}

// Shortest text that reads back as the same value (0.35, not 0.34999999999999998).
template <class T>
std::string number_text(T v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

Status int_assign(const std::vector<std::string>& items, int64_t min, int64_t max, int64_t& out) {
    Status s = scalar_only(items);
    if (!s) return s;
    int64_t v = 0;
    if (!parse_int(items[0], v)) return Status::error("'" + items[0] + "' is not an integer");
    if (v < min || v > max) {
        return Status::error(items[0] + " is outside [" + std::to_string(min) + ", " + std::to_string(max) +
                             "]");
    }
    out = v;
    return Status::ok();
}

// `not_a_number` names what else the value may be, for the error ("a number" alone by default).
Status double_assign(const std::vector<std::string>& items, double min, double max, double& out,
                     const std::string& not_a_number = "is not a number") {
    Status s = scalar_only(items);
    if (!s) return s;
    double v = 0;
    if (!parse_double(items[0], v)) return Status::error("'" + items[0] + "' " + not_a_number);
    if (v < min || v > max) {
        return Status::error(items[0] + " is outside [" + number_text(min) + ", " + number_text(max) + "]");
    }
    out = v;
    return Status::ok();
}

}  // namespace

Status read_config_file(const std::string& path, ConfigValues& values) {
    std::ifstream in(path);
    if (!in) return Status::error(path + ": cannot open config file");
    YAML::Node root;
    try {
        root = YAML::Load(in);
    } catch (const YAML::Exception& e) {
        return Status::error(path + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
    }
    if (root.IsNull()) return Status::ok();  // empty file: all defaults
    if (!root.IsMap()) return Status::error(path + ": the top level must be a map of keys");
    return flatten(path, root, "", values);
}

Status parse_config_override(const std::string& assignment, ConfigValues& values) {
    const size_t eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0) {
        return Status::error("command line: '" + assignment + "' is not KEY=VALUE");
    }
    const std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    ConfigValue value;
    value.origin = "command line";
    if (!text.empty() && text.front() == '[') {
        YAML::Node node;
        try {
            node = YAML::Load(text);
        } catch (const YAML::Exception& e) {
            return Status::error("command line: key '" + key + "': bad list '" + text + "'");
        }
        if (!node.IsSequence()) return Status::error("command line: key '" + key + "': bad list");
        value.is_list = true;
        for (const auto& item : node) value.items.push_back(item.Scalar());
    } else {
        value.items.push_back(text);
    }
    values[key] = std::move(value);
    return Status::ok();
}

void ConfigSchema::add_entry(Entry entry) {
    entries_.push_back(std::move(entry));
}

void ConfigSchema::add(const std::string& key, bool* target, std::string doc) {
    add_entry({key, std::move(doc), "true or false", *target ? "true" : "false", false,
               [target] { return std::string(*target ? "true" : "false"); },
               [target](const std::vector<std::string>& items) {
                   Status s = scalar_only(items);
                   if (!s) return s;
                   const std::string& t = items[0];
                   if (t == "true" || t == "yes" || t == "on") {
                       *target = true;
                   } else if (t == "false" || t == "no" || t == "off") {
                       *target = false;
                   } else {
                       return Status::error("'" + t + "' is not true or false");
                   }
                   return Status::ok();
               }});
}

void ConfigSchema::add(const std::string& key, int64_t* target, std::string doc, int64_t min, int64_t max) {
    add_entry({key, std::move(doc), "integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]",
               std::to_string(*target), false, [target] { return std::to_string(*target); },
               [target, min, max](const std::vector<std::string>& items) {
                   return int_assign(items, min, max, *target);
               }});
}

void ConfigSchema::add(const std::string& key, int* target, std::string doc, int min, int max) {
    add_entry({key, std::move(doc), "integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]",
               std::to_string(*target), false, [target] { return std::to_string(*target); },
               [target, min, max](const std::vector<std::string>& items) {
                   int64_t v = 0;
                   Status s = int_assign(items, min, max, v);
                   if (s) *target = static_cast<int>(v);
                   return s;
               }});
}

void ConfigSchema::add(const std::string& key, uint32_t* target, std::string doc, uint32_t min,
                       uint32_t max) {
    add_entry({key, std::move(doc), "integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]",
               std::to_string(*target), false, [target] { return std::to_string(*target); },
               [target, min, max](const std::vector<std::string>& items) {
                   int64_t v = 0;
                   Status s = int_assign(items, min, max, v);
                   if (s) *target = static_cast<uint32_t>(v);
                   return s;
               }});
}

void ConfigSchema::add(const std::string& key, double* target, std::string doc, double min, double max) {
    add_entry({key, std::move(doc), "number in [" + number_text(min) + ", " + number_text(max) + "]",
               number_text(*target), false, [target] { return number_text(*target); },
               [target, min, max](const std::vector<std::string>& items) {
                   return double_assign(items, min, max, *target);
               }});
}

void ConfigSchema::add(const std::string& key, std::optional<double>* target, std::string doc, double min,
                       double max, const std::string& unset_word) {
    const auto text = [target, unset_word] { return *target ? number_text(**target) : unset_word; };
    add_entry({key, std::move(doc),
               "number in [" + number_text(min) + ", " + number_text(max) + "], or " + unset_word, text(),
               false, text, [target, min, max, unset_word](const std::vector<std::string>& items) {
                   if (items.size() == 1 && items[0] == unset_word) {
                       target->reset();
                       return Status::ok();
                   }
                   double v = 0;
                   Status s =
                       double_assign(items, min, max, v, "is neither a number nor '" + unset_word + "'");
                   if (s) *target = v;
                   return s;
               }});
}

void ConfigSchema::add(const std::string& key, std::string* target, std::string doc,
                       std::vector<std::string> allowed) {
    std::string type_text = "text";
    if (!allowed.empty()) {
        type_text = "one of:";
        for (const auto& a : allowed) type_text += " " + a;
    }
    add_entry(
        {key, std::move(doc), type_text, quote_yaml(*target), false, [target] { return quote_yaml(*target); },
         [target, allowed](const std::vector<std::string>& items) {
             Status s = scalar_only(items);
             if (!s) return s;
             if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), items[0]) == allowed.end()) {
                 std::string list;
                 for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
                 return Status::error("'" + items[0] + "' is not one of: " + list);
             }
             *target = items[0];
             return Status::ok();
         }});
}

void ConfigSchema::add_choice(const std::string& key, std::string doc, std::vector<std::string> words,
                              std::function<int()> get, std::function<void(int)> set) {
    std::string type_text = "one of:";
    for (const auto& w : words) type_text += " " + w;
    auto show = [words, get] {
        const int i = get();
        return i < 0 ? std::string("''") : quote_yaml(words[static_cast<size_t>(i)]);
    };
    add_entry({key, std::move(doc), type_text, show(), false, show,
               [words, set](const std::vector<std::string>& items) {
                   Status s = scalar_only(items);
                   if (!s) return s;
                   const auto it = std::find(words.begin(), words.end(), items[0]);
                   if (it == words.end()) {
                       std::string list;
                       for (const auto& w : words) list += (list.empty() ? "" : ", ") + w;
                       return Status::error("'" + items[0] + "' is not one of: " + list);
                   }
                   set(static_cast<int>(it - words.begin()));
                   return Status::ok();
               }});
}

void ConfigSchema::add(const std::string& key, std::vector<std::string>* target, std::string doc) {
    auto show = [target] {
        std::string text = "[";
        for (size_t i = 0; i < target->size(); ++i) text += (i ? ", " : "") + quote_yaml((*target)[i]);
        return text + "]";
    };
    add_entry({key, std::move(doc), "list of text", show(), true, show,
               [target](const std::vector<std::string>& items) {
                   *target = items;
                   return Status::ok();
               }});
}

bool ConfigSchema::has_key(const std::string& key) const {
    return std::any_of(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.key == key; });
}

std::vector<std::string> ConfigSchema::keys() const {
    std::vector<std::string> out;
    for (const auto& e : entries_) out.push_back(e.key);
    return out;
}

Status ConfigSchema::apply(const ConfigValues& values) const {
    for (const auto& [key, value] : values) {
        const std::string& wanted = key;  // a structured binding cannot be captured before C++20 in clang 14
        const auto it =
            std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.key == wanted; });
        if (it == entries_.end()) {
            std::string best;
            size_t best_distance = 4;  // suggest only close matches
            for (const auto& e : entries_) {
                const size_t d = edit_distance(key, e.key);
                if (d < best_distance) {
                    best_distance = d;
                    best = e.key;
                }
            }
            return Status::error(value.origin + ": unknown key '" + key + "'" +
                                 (best.empty() ? "" : " (did you mean '" + best + "'?)"));
        }
        if (value.is_list && !it->is_list) {
            return Status::error(value.origin + ": key '" + key + "': expected " + it->type_text +
                                 ", got a list");
        }
        Status s = it->assign(value.items);
        if (!s) {
            return Status::error(value.origin + ": key '" + key + "': " + s.message() + " (expected " +
                                 it->type_text + ")");
        }
    }
    return Status::ok();
}

std::string ConfigSchema::describe() const {
    // Rebuild nesting from the dotted keys, in declaration order.
    std::ostringstream out;
    std::vector<std::string> open;  // currently open map path
    for (const auto& e : entries_) {
        std::vector<std::string> parts;
        std::stringstream ss(e.key);
        for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
        size_t common = 0;
        while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) {
            ++common;
        }
        open.resize(common);
        for (size_t i = common; i + 1 < parts.size(); ++i) {
            if (i == 0) out << "\n";
            out << std::string(2 * i, ' ') << parts[i] << ":\n";
            open.push_back(parts[i]);
        }
        const std::string indent(2 * (parts.size() - 1), ' ');
        const std::string value = e.show();
        out << indent << "# " << e.doc << " (" << e.type_text;
        if (value != e.default_text) out << "; default " << e.default_text;
        out << ")\n" << indent << parts.back() << ": " << value << "\n";
    }
    return out.str();
}

Status load_config(const ConfigSchema& schema, const std::string& path,
                   const std::vector<std::string>& overrides) {
    ConfigValues values;
    if (!path.empty()) {
        Status s = read_config_file(path, values);
        if (!s) return s;
    }
    for (const auto& o : overrides) {
        Status s = parse_config_override(o, values);
        if (!s) return s;
    }
    return schema.apply(values);
}

}  // namespace nirtrack
