#include "nirtrack/common/cli.h"

#include <cerrno>
#include <cstdlib>
#include <iostream>
#include <ostream>
#include <sstream>

#include "nirtrack/common/version.h"

namespace nirtrack {

const char* version_number() {
    return NIRTRACK_VERSION;
}

std::string version_string(const std::string& program) {
    return program + " " + NIRTRACK_VERSION + " (git " + NIRTRACK_GIT_REVISION + ")";
}

ArgParser::ArgParser(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {}

void ArgParser::flag(const std::string& name, bool* target, const std::string& help) {
    options_.push_back({name, "", help, [target](const std::string&, std::string&) {
                            *target = true;
                            return true;
                        }});
}

void ArgParser::option(const std::string& name, std::string* target, const std::string& metavar,
                       const std::string& help) {
    options_.push_back({name, metavar, help, [target](const std::string& v, std::string&) {
                            *target = v;
                            return true;
                        }});
}

void ArgParser::option(const std::string& name, double* target, const std::string& metavar,
                       const std::string& help) {
    options_.push_back({name, metavar, help, [target](const std::string& v, std::string& error) {
                            char* end = nullptr;
                            errno = 0;
                            const double d = std::strtod(v.c_str(), &end);
                            if (v.empty() || *end != '\0' || errno != 0) {
                                error = "'" + v + "' is not a number";
                                return false;
                            }
                            *target = d;
                            return true;
                        }});
}

void ArgParser::option(const std::string& name, int* target, const std::string& metavar,
                       const std::string& help) {
    options_.push_back({name, metavar, help, [target](const std::string& v, std::string& error) {
                            char* end = nullptr;
                            errno = 0;
                            const long n = std::strtol(v.c_str(), &end, 10);
                            if (v.empty() || *end != '\0' || errno != 0) {
                                error = "'" + v + "' is not an integer";
                                return false;
                            }
                            *target = static_cast<int>(n);
                            return true;
                        }});
}

void ArgParser::repeated(const std::string& name, std::vector<std::string>* target,
                         const std::string& metavar, const std::string& help) {
    options_.push_back({name, metavar, help, [target](const std::string& v, std::string&) {
                            target->push_back(v);
                            return true;
                        }});
}

void ArgParser::alias_for_key(const std::string& name, const std::string& key,
                              std::vector<std::string>* assignments, const std::string& metavar,
                              const std::string& help) {
    options_.push_back({name, metavar, help + " (config key " + key + ")",
                        [key, assignments](const std::string& v, std::string&) {
                            assignments->push_back(key + "=" + v);
                            return true;
                        }});
}

void ArgParser::positional(const std::string& name, std::string* target, const std::string& help,
                           bool required) {
    positionals_.push_back({name, target, help, required});
}

void ArgParser::epilog(const std::string& text) {
    epilog_ = text;
}

std::string ArgParser::help() const {
    std::ostringstream out;
    out << "usage: " << program_ << " [options]";
    for (const auto& p : positionals_) out << (p.required ? " " : " [") << p.name << (p.required ? "" : "]");
    out << "\n\n" << summary_ << "\n";
    if (!positionals_.empty()) {
        out << "\narguments:\n";
        for (const auto& p : positionals_) out << "  " << p.name << "\n      " << p.help << "\n";
    }
    out << "\noptions:\n";
    for (const auto& o : options_) {
        out << "  " << o.name << (o.metavar.empty() ? "" : " " + o.metavar) << "\n      " << o.help << "\n";
    }
    out << "  --help\n      show this help and exit\n  --version\n      show the version and exit\n";
    if (!epilog_.empty()) out << "\n" << epilog_ << "\n";
    return out.str();
}

ArgParser::Outcome ArgParser::parse(int argc, char** argv, std::ostream& out, std::ostream& err, int first) {
    size_t next_positional = 0;
    for (int i = first; i < argc; ++i) {
        std::string arg = argv[i];
        if (arg == "--help" || arg == "-h") {
            out << help();
            return Outcome::kExitOk;
        }
        if (arg == "--version") {
            out << version_string(program_) << "\n";
            return Outcome::kExitOk;
        }
        if (arg.size() > 1 && arg[0] == '-' &&
            !(arg.size() > 1 && std::isdigit(static_cast<unsigned char>(arg[1])))) {
            std::string value;
            bool has_inline = false;
            const size_t eq = arg.find('=');
            if (eq != std::string::npos) {
                value = arg.substr(eq + 1);
                arg = arg.substr(0, eq);
                has_inline = true;
            }
            const Option* match = nullptr;
            for (const auto& o : options_) {
                if (o.name == arg) match = &o;
            }
            if (match == nullptr) {
                err << program_ << ": unknown option '" << arg << "' (see " << program_ << " --help)\n";
                return Outcome::kExitError;
            }
            if (!match->metavar.empty() && !has_inline) {
                if (i + 1 >= argc) {
                    err << program_ << ": option " << arg << " needs a value " << match->metavar << "\n";
                    return Outcome::kExitError;
                }
                value = argv[++i];
            } else if (match->metavar.empty() && has_inline) {
                err << program_ << ": option " << arg << " takes no value\n";
                return Outcome::kExitError;
            }
            std::string error;
            if (!match->apply(value, error)) {
                err << program_ << ": option " << arg << ": " << error << "\n";
                return Outcome::kExitError;
            }
            continue;
        }
        if (next_positional >= positionals_.size()) {
            err << program_ << ": unexpected argument '" << arg << "' (see " << program_ << " --help)\n";
            return Outcome::kExitError;
        }
        *positionals_[next_positional++].target = arg;
    }
    for (size_t p = next_positional; p < positionals_.size(); ++p) {
        if (positionals_[p].required) {
            err << program_ << ": missing argument " << positionals_[p].name << " (see " << program_
                << " --help)\n";
            return Outcome::kExitError;
        }
    }
    return Outcome::kRun;
}

}  // namespace nirtrack

namespace nirtrack {

std::optional<int> ArgParser::parse_or_exit(int argc, char** argv, int first) {
    switch (parse(argc, argv, std::cout, std::cerr, first)) {
        case Outcome::kExitOk:
            return 0;
        case Outcome::kExitError:
            return 2;
        case Outcome::kRun:
            break;
    }
    return std::nullopt;
}

}  // namespace nirtrack
