// Crash-safe file replacement: a reader sees either the old file or the new one, never a torn
// mix, whatever happens to the writer. The previous version is kept as <path>.bak.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace mcl::io {

// Writes `content` to <path>.tmp.<pid>, fsyncs it, keeps the current <path> as <path>.bak
// (hard link, so <path> itself never disappears), renames the temp file over <path> and fsyncs
// the directory. Throws std::runtime_error (with errno text) and leaves <path> untouched on failure.
void write_file_atomically(const std::string& path, const std::string& content);

// Same, with the content produced by `writer` into the temp file's stream (for large outputs).
void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& writer);

}  // namespace mcl::io
