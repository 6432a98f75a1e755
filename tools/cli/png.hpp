#pragma once
// The PNG files of the picture commands (egi, plot-errors): a canvas encoded by cairo into memory,
// then written atomically.
#include "canvas.hpp"

#include <string>

namespace bmm::cli {

/// Writes `canvas` as a PNG file at `path`: encoded in memory, written into a temporary file beside
/// it, then renamed onto it, so a failure leaves no partial file (and an existing file unchanged).
/// Throws std::runtime_error "PATH: cannot write (reason)" (also when drawing or encoding failed:
/// "PATH: cannot write (PNG encoding failed: out of memory)"), "PATH: is a directory (...)".
void write_png(const std::string& path, const Canvas& canvas);

}  // namespace bmm::cli
