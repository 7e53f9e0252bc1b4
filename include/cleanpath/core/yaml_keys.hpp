#pragma once
// Checks yaml-cpp does not make on the files people edit (job.yaml, calib.yaml): yaml-cpp keeps one
// of two equal keys in a map without a word, and YAML::Load reads the first of several documents
// and ignores the rest. Both silently drop what the user wrote.
#include <filesystem>
#include <string>

namespace cleanpath {

/// Scans `text` as YAML events and throws Error(origin, ...) for a key that appears twice in one
/// map, at any depth ("key 'segment.h_mm' appears twice (lines 2 and 5)", at the second line), for
/// a second YAML document ("---" after a document), and for text that is not valid YAML.
void check_yaml_keys(const std::string& text, const std::filesystem::path& origin);

}  // namespace cleanpath
