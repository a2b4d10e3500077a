// Number formatting for the offline tool's text outputs.
#pragma once

#include <string>

namespace gaitd::offline {

// Appends the shortest decimal form of x that reads back as exactly x (std::to_chars), so
// that files written by gaitd-offline replay bit for bit.
void append_number(std::string& out, double x);

// x rounded to `decimals` decimal places, with -0 turned into 0: for values meant for
// people (stride lengths to the micrometre, not to the seventeenth digit).
double rounded(double x, int decimals);

}  // namespace gaitd::offline
