#include "nirtrack/dds/message_json.h"

#include <sstream>

namespace nirtrack::dds {

namespace {

void write_text(const Json& value, int indent, std::ostringstream& out) {
    const std::string pad(static_cast<size_t>(indent) * 2, ' ');
    if (value.is_object()) {
        for (const auto& [key, item] : value.items()) {
            if ((item.is_object() && !item.empty()) ||
                (item.is_array() && !item.empty() && !item.front().is_primitive())) {
                out << pad << key << ":\n";
                write_text(item, indent + 1, out);
            } else {
                out << pad << key << ": ";
                write_text(item, 0, out);
            }
        }
    } else if (value.is_array()) {
        if (value.empty() || value.front().is_primitive()) {
            out << value.dump() << "\n";
            return;
        }
        for (const auto& item : value) {
            out << pad << "-\n";
            write_text(item, indent + 1, out);
        }
    } else {
        out << value.dump() << "\n";
    }
}

}  // namespace

std::string json_to_text(const Json& value) {
    std::ostringstream out;
    write_text(value, 0, out);
    return out.str();
}

}  // namespace nirtrack::dds
