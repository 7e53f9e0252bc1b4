#include "cleanpath/core/yaml_keys.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <map>
#include <sstream>
#include <vector>

#include <fmt/format.h>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

// Follows the event stream with a stack of open collections. In a map, nodes alternate key, value;
// a scalar key is recorded with its line under the map's dotted path.
class KeyScanner : public YAML::EventHandler {
 public:
  explicit KeyScanner(std::filesystem::path origin) : origin_(std::move(origin)) {}
  int documents = 0;

  void OnDocumentStart(const YAML::Mark& m) override {
    if (++documents > 1)
      throw Error(origin_, "a second YAML document ('---'): a file holds one, the rest would be ignored",
                  Location::line(line(m)));
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t) override { leaf(m, nullptr); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override { leaf(m, nullptr); }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t, const std::string& value) override {
    leaf(m, &value);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    open(m, false);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    open(m, true);
  }
  void OnMapEnd() override { close(); }

 private:
  struct Frame {
    bool map = false;
    bool want_key = true;
    std::string path;
    std::string key;  // the current key (for the path of a value below it)
    bool complex_key = false;
    std::map<std::string, std::uint64_t> lines;
  };
  static std::uint64_t line(const YAML::Mark& m) { return static_cast<std::uint64_t>(m.line + 1); }

  // A node starts; `key` is its text when it is a scalar.
  void begin(const YAML::Mark& m, const std::string* key) {
    if (stack_.empty() || !stack_.back().map || !stack_.back().want_key) return;
    Frame& f = stack_.back();
    if (!key) {
      f.key.clear();  // a map or list as a key: walk() refuses it
      f.complex_key = true;
      return;
    }
    f.key = *key;
    f.complex_key = false;
    const std::string full = f.path.empty() ? *key : f.path + "." + *key;
    const auto [it, fresh] = f.lines.emplace(*key, line(m));
    if (!fresh)
      throw Error(origin_,
                  fmt::format("key '{}' appears twice (lines {} and {}); only one would count",
                              printable(full), it->second, line(m)),
                  Location::line(line(m)));
  }
  // A node ended: in a map, key and value alternate.
  void end() {
    if (!stack_.empty() && stack_.back().map) stack_.back().want_key = !stack_.back().want_key;
  }
  void leaf(const YAML::Mark& m, const std::string* value) {
    begin(m, value);
    end();
  }
  void open(const YAML::Mark& m, bool map) {
    begin(m, nullptr);
    std::string path;
    if (!stack_.empty()) {
      const Frame& p = stack_.back();
      path = (p.map && !p.want_key) ? (p.path.empty() ? p.key : p.path + "." + p.key) : p.path;
    }
    Frame f;
    f.map = map;
    f.path = std::move(path);
    stack_.push_back(std::move(f));
  }
  void close() {
    if (!stack_.empty()) stack_.pop_back();
    end();
  }

  std::filesystem::path origin_;
  std::vector<Frame> stack_;
};

}  // namespace

void check_yaml_keys(const std::string& text, const std::filesystem::path& origin) {
  std::istringstream in(text);
  KeyScanner scanner(origin);
  try {
    YAML::Parser parser(in);
    while (parser.HandleNextDocument(scanner)) {
    }
  } catch (const YAML::Exception& e) {
    throw Error(origin, "not valid YAML: " + printable(e.msg),
                Location::line(static_cast<std::uint64_t>(e.mark.line + 1)));
  }
}


}  // namespace cleanpath
