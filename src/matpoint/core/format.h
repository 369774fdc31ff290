#pragma once
/// Short number formatting for messages (6 significant digits, no trailing noise).
#include <sstream>
#include <string>

namespace matpoint {

inline std::string format_number(double v) {
    std::ostringstream s;
    s.precision(6);
    s << v;
    return s.str();
}

}  // namespace matpoint
