#pragma once
// Where a request's fields come from: a JSON object (the HTTP API) or the command line (the CLI).
// Both spell a field by its JSON name; on the command line field `name` is `--name VALUE`, a
// list is comma-separated (`--frequencies 3,4`) or `@FILE` (whitespace-separated values in a
// file), an object's fields are `--name-field` (`--roi-center V --roi-radius R`) and each item of
// `handles` is one `--handle V:X,Y,Z` (`V:X,Y,Z:R` with a region radius). A request kind's parser
// (requests.h) reads its fields through this interface only, so both front ends share every
// default, range and message. Every failure is a ParameterError whose message names the field as
// its source spells it (label()): HTTP answers it 422, the CLI exits with status 2. A parser never
// asks which source it reads: what differs between them (how a value or a missing field is written
// in a message, the command line's two spellings of one field) is the source's to say.
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "lapmesh/spectrum.h"

namespace lapmesh::requests {

// Upper bounds the lists of a request are checked against before they are built.
struct Limits {
  int vertices = std::numeric_limits<int>::max();  // of the mesh the request is for
  int max_k = std::numeric_limits<int>::max();     // eigenpairs a spectrum may have (--max-k)
  // The eigenpairs this mesh can have (below the vertex count, and the eigensolver's own bound).
  int eigenpairs_for_mesh() const { return std::min(vertices - 1, max_eigenpairs(vertices)); }
  // The largest k a spectrum of this mesh may have: what the mesh can have and max_k.
  int largest_k() const { return std::min(max_k, eigenpairs_for_mesh()); }
};

// One handle of an edit: a vertex and where it goes, and the radius (along edges, on the mesh's
// stored shape, as an ROI ball's) of its region, the vertices that move with it as one piece
// (edit_problem); 0: the vertex alone.
struct Handle {
  int vertex = 0;
  Eigen::RowVector3d position = Eigen::RowVector3d::Zero();
  double region = 0;
};

class Fields {
 public:
  virtual ~Fields() = default;
  // The field as its source spells it in messages: "\"k\"" or "--k".
  virtual std::string label(std::string_view name) const = 0;
  // A value as its source writes it in messages: "\"sharpen\"" or "'sharpen'".
  virtual std::string quote(std::string_view value) const = 0;
  // How the source writes field `name` of a shape, for a message that says what is missing:
  // ids "ids" or "I,J,... or @FILE"; a ball "{\"center\", \"radius\"}" or
  // "--roi-center V --roi-radius R"; handles "\"handles\": [{\"vertex\": i, ...}, ...]" or
  // "--handle V:X,Y,Z[:R]".
  enum class Shape { ids, ball, handles };
  virtual std::string example(std::string_view name, Shape shape) const = 0;
  virtual bool has(std::string_view name) const = 0;
  // Each getter: nullopt when the field is absent, ParameterError when it is malformed. A list
  // longer than max_count is refused before it is built.
  virtual std::optional<std::string> text(std::string_view name) = 0;
  virtual std::optional<int> integer(std::string_view name) = 0;
  virtual std::optional<double> number(std::string_view name) = 0;
  virtual std::optional<std::vector<int>> integers(std::string_view name, int max_count) = 0;
  virtual std::optional<std::vector<double>> numbers(std::string_view name, int max_count) = 0;
  virtual std::optional<std::vector<Handle>> handles(std::string_view name, int max_count) = 0;
  // An object field ({"center", "radius"} / --roi-center, --roi-radius), or null when absent.
  virtual std::unique_ptr<Fields> object(std::string_view name) = 0;
  // Whether `name` holds an object rather than a list or a value; ParameterError when the source
  // gives it as both (the command line's --roi with --roi-center).
  virtual bool is_object(std::string_view name) const = 0;
  // Refuses a field that is not among `takes` (a misspelt or misplaced parameter is never
  // ignored), naming it and listing `takes`; `what` says for what ("a taubin filter"). The
  // command line's own parser refuses unread options (cli::Args), so there it does nothing.
  virtual void only(const std::set<std::string>& takes, const std::string& what) const = 0;
};

// A JSON object's fields (the body of an HTTP request).
class JsonFields : public Fields {
 public:
  explicit JsonFields(const nlohmann::json& object, std::string prefix = "");
  // Fields of the object that its front end reads itself, beside the request's (the HTTP edit's
  // "answer" and "drag"): only() accepts them and lists them among those taken.
  void also_takes(std::set<std::string> names) { also_takes_ = std::move(names); }
  std::string label(std::string_view name) const override;
  std::string quote(std::string_view value) const override;
  std::string example(std::string_view name, Shape shape) const override;
  bool has(std::string_view name) const override;
  std::optional<std::string> text(std::string_view name) override;
  // true or false (JSON only: the HTTP-only "keep" has no option).
  std::optional<bool> flag(std::string_view name);
  std::optional<int> integer(std::string_view name) override;
  std::optional<double> number(std::string_view name) override;
  std::optional<std::vector<int>> integers(std::string_view name, int max_count) override;
  std::optional<std::vector<double>> numbers(std::string_view name, int max_count) override;
  std::optional<std::vector<Handle>> handles(std::string_view name, int max_count) override;
  std::unique_ptr<Fields> object(std::string_view name) override;
  bool is_object(std::string_view name) const override;
  void only(const std::set<std::string>& takes, const std::string& what) const override;

 private:
  const nlohmann::json* value(std::string_view name) const;
  const nlohmann::json& object_;
  std::string prefix_;  // "roi." inside "roi", for labels
  std::set<std::string> also_takes_;
};

// The command line's options, as the CLI's argument parser hands them over (cli::Args).
class Options {
 public:
  virtual ~Options() = default;
  // The value of `--name VALUE` / `--name=VALUE`, or nullopt; given twice is a ParameterError.
  virtual std::optional<std::string> option(std::string_view name) = 0;
  // Every value of a repeatable option, in order.
  virtual std::vector<std::string> repeated_option(std::string_view name) = 0;
  // Whether the option is given (without using it up).
  virtual bool given(std::string_view name) const = 0;
};

// Command-line options as fields: field `name` is `--name` (`prefix` + name inside an object).
class OptionFields : public Fields {
 public:
  explicit OptionFields(Options& options, std::string prefix = "--");
  std::string label(std::string_view name) const override;
  std::string quote(std::string_view value) const override;
  std::string example(std::string_view name, Shape shape) const override;
  bool has(std::string_view name) const override;
  std::optional<std::string> text(std::string_view name) override;
  std::optional<int> integer(std::string_view name) override;
  std::optional<double> number(std::string_view name) override;
  std::optional<std::vector<int>> integers(std::string_view name, int max_count) override;
  std::optional<std::vector<double>> numbers(std::string_view name, int max_count) override;
  std::optional<std::vector<Handle>> handles(std::string_view name, int max_count) override;
  std::unique_ptr<Fields> object(std::string_view name) override;
  bool is_object(std::string_view name) const override;
  void only(const std::set<std::string>&, const std::string&) const override {}

 private:
  // The items of a list option: comma-separated, or the whitespace-separated tokens of @FILE.
  std::optional<std::vector<std::string>> items(std::string_view name, int max_count);
  Options& options_;
  std::string prefix_;
};

// One of `names` as field `name` (listed in the message), `fallback` when absent; without one an
// absent field is a ParameterError saying that `what` needs it. Returns the index in `names`.
int choice(Fields& fields, std::string_view name, const std::optional<std::string>& fallback,
           const std::vector<std::string>& names, const std::string& what);

// Numbers as the command line writes them; malformed is a ParameterError naming `what`.
int parse_int(std::string_view text, std::string_view what);
double parse_double(std::string_view text, std::string_view what);

}  // namespace lapmesh::requests
