#pragma once
/// Typed errors. Library code throws; only the command line prints and chooses the exit code.
#include <stdexcept>
#include <string>

namespace matpoint {

/// Bad user input (scene, material, command line). Exit code 2.
/// The message is one line: "file: /json/pointer: what is wrong (valid choices)".
class InputError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The simulation itself failed (inverted element, NaN, blow-up). Exit code 3.
/// The message names step, time, particle id, body, model and the offending value.
class SimulationError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Output could not be written (disk full, permissions). Exit code 4.
class IoError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace matpoint
