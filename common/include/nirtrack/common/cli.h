// Command-line parsing shared by every nirtrack executable.
//
// Every binary answers --help (usage, every option, exit 0) and --version.
// Unknown options and missing arguments are errors that name the option and
// point at --help (exit 2).
#pragma once

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace nirtrack {

// "nirtrack 0.1.0 (git abc1234)"
std::string version_string(const std::string& program);
// "0.1.0"
const char* version_number();

class ArgParser {
public:
    ArgParser(std::string program, std::string summary);

    // --name (no value)
    void flag(const std::string& name, bool* target, const std::string& help);
    // --name VALUE
    void option(const std::string& name, std::string* target, const std::string& metavar,
                const std::string& help);
    void option(const std::string& name, double* target, const std::string& metavar, const std::string& help);
    void option(const std::string& name, int* target, const std::string& metavar, const std::string& help);
    // --name VALUE, may repeat; values are appended.
    void repeated(const std::string& name, std::vector<std::string>* target, const std::string& metavar,
                  const std::string& help);
    // --name VALUE translated into "--set key=VALUE" style assignments.
    void alias_for_key(const std::string& name, const std::string& key, std::vector<std::string>* assignments,
                       const std::string& metavar, const std::string& help);
    // A positional argument, in order of declaration.
    void positional(const std::string& name, std::string* target, const std::string& help,
                    bool required = true);
    // Free text printed after the options in --help.
    void epilog(const std::string& text);

    enum class Outcome { kRun, kExitOk, kExitError };
    // Parses argv[first..argc). --help / --version print to `out` and return kExitOk;
    // errors print to `err` and return kExitError.
    Outcome parse(int argc, char** argv, std::ostream& out, std::ostream& err, int first = 1);
    // parse() to std::cout / std::cerr; the exit code if the program should
    // stop now (0 after --help/--version, 2 on a bad command line).
    std::optional<int> parse_or_exit(int argc, char** argv, int first = 1);
    std::string help() const;
    const std::string& program() const { return program_; }

private:
    struct Option {
        std::string name;
        std::string metavar;  // empty for flags
        std::string help;
        std::function<bool(const std::string&, std::string&)> apply;  // value -> ok, error text
    };
    struct Positional {
        std::string name;
        std::string* target;
        std::string help;
        bool required;
    };
    std::string program_;
    std::string summary_;
    std::string epilog_;
    std::vector<Option> options_;
    std::vector<Positional> positionals_;
};

}  // namespace nirtrack
