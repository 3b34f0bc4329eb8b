#include "terrain/config/options_file.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include "common/config/field_options.pb.h"

namespace terrain {
namespace config {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;
using google::protobuf::TextFormat;

class CollectingErrorPrinter : public google::protobuf::io::ErrorCollector {
 public:
  explicit CollectingErrorPrinter(std::string source) : source_(std::move(source)) {}
  void AddError(int line, int column, const std::string& message) override {
    Add(line, column, "error", message);
  }
  void AddWarning(int line, int column, const std::string& message) override {
    Add(line, column, "warning", message);
  }
  const std::string& text() const { return text_; }

 private:
  void Add(int line, int column, const char* kind, const std::string& message) {
    std::ostringstream out;
    // The tokenizer counts from 0; editors count from 1.
    out << source_ << ":" << (line + 1) << ":" << (column + 1) << ": " << message;
    if (!text_.empty()) text_ += "\n";
    text_ += out.str();
    (void)kind;
  }
  std::string source_;
  std::string text_;
};

std::string FormatNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

double NumericValue(const Message& message, const FieldDescriptor* field, int index) {
  const Reflection* r = message.GetReflection();
  const bool repeated = field->is_repeated();
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
      return repeated ? r->GetRepeatedInt32(message, field, index) : r->GetInt32(message, field);
    case FieldDescriptor::CPPTYPE_INT64:
      return static_cast<double>(repeated ? r->GetRepeatedInt64(message, field, index)
                                          : r->GetInt64(message, field));
    case FieldDescriptor::CPPTYPE_UINT32:
      return repeated ? r->GetRepeatedUInt32(message, field, index) : r->GetUInt32(message, field);
    case FieldDescriptor::CPPTYPE_UINT64:
      return static_cast<double>(repeated ? r->GetRepeatedUInt64(message, field, index)
                                          : r->GetUInt64(message, field));
    case FieldDescriptor::CPPTYPE_FLOAT:
      return repeated ? r->GetRepeatedFloat(message, field, index) : r->GetFloat(message, field);
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return repeated ? r->GetRepeatedDouble(message, field, index) : r->GetDouble(message, field);
    default:
      return 0.0;
  }
}

bool IsNumeric(const FieldDescriptor* field) {
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64:
    case FieldDescriptor::CPPTYPE_FLOAT:
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return true;
    default:
      return false;
  }
}

class Validator {
 public:
  Validator(std::string source, const TextFormat::ParseInfoTree* tree)
      : source_(std::move(source)), tree_(tree) {}

  void Check(const Message& message, const std::string& prefix,
             const TextFormat::ParseInfoTree* tree) const {
    const auto* descriptor = message.GetDescriptor();
    const Reflection* r = message.GetReflection();
    for (int i = 0; i < descriptor->field_count(); ++i) {
      const FieldDescriptor* field = descriptor->field(i);
      const std::string path = prefix.empty() ? field->name() : prefix + "." + field->name();
      const auto& opts = field->options();
      if (field->is_repeated()) {
        const int count = r->FieldSize(message, field);
        if (opts.GetExtension(non_empty) && count == 0) {
          Fail(tree, field, -1, path, "must not be empty");
        }
        for (int k = 0; k < count; ++k) {
          const std::string item = path + "[" + std::to_string(k) + "]";
          if (field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
            Check(r->GetRepeatedMessage(message, field, k), item,
                  tree ? tree->GetTreeForNested(field, k) : nullptr);
          } else {
            CheckScalar(message, field, k, item, tree);
          }
        }
        continue;
      }
      if (field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
        // Unset sub-messages hold their defaults; validate those too.
        Check(r->GetMessage(message, field), path,
              (tree && r->HasField(message, field)) ? tree->GetTreeForNested(field, -1) : nullptr);
        continue;
      }
      CheckScalar(message, field, -1, path, tree);
    }
  }

 private:
  void CheckScalar(const Message& message, const FieldDescriptor* field, int index,
                   const std::string& path, const TextFormat::ParseInfoTree* tree) const {
    const auto& opts = field->options();
    const std::string unit = opts.HasExtension(config::unit) ? " [" + opts.GetExtension(config::unit) + "]" : "";
    if (field->cpp_type() == FieldDescriptor::CPPTYPE_STRING) {
      const Reflection* r = message.GetReflection();
      const std::string value =
          index >= 0 ? r->GetRepeatedString(message, field, index) : r->GetString(message, field);
      if (opts.GetExtension(non_empty) && value.empty()) Fail(tree, field, index, path, "must not be empty");
      return;
    }
    if (!IsNumeric(field)) return;
    const double value = NumericValue(message, field, index);
    if (std::isnan(value)) Fail(tree, field, index, path, "is NaN");
    if (opts.HasExtension(config::min)) {
      const double lo = opts.GetExtension(config::min);
      const bool exclusive = opts.GetExtension(min_exclusive);
      if (exclusive ? !(value > lo) : !(value >= lo)) {
        Fail(tree, field, index, path,
             FormatNumber(value) + " is " + (exclusive ? "not above" : "below") + " the minimum " +
                 FormatNumber(lo) + unit);
      }
    }
    if (opts.HasExtension(config::max)) {
      const double hi = opts.GetExtension(config::max);
      const bool exclusive = opts.GetExtension(max_exclusive);
      if (exclusive ? !(value < hi) : !(value <= hi)) {
        Fail(tree, field, index, path,
             FormatNumber(value) + " is " + (exclusive ? "not below" : "above") + " the maximum " +
                 FormatNumber(hi) + unit);
      }
    }
    if (std::isinf(value) && !opts.HasExtension(config::max) && !opts.HasExtension(config::min)) {
      Fail(tree, field, index, path, "is infinite");
    }
  }

  [[noreturn]] void Fail(const TextFormat::ParseInfoTree* tree, const FieldDescriptor* field,
                         int index, const std::string& path, const std::string& what) const {
    std::ostringstream out;
    out << source_;
    bool located = false;
    // A repeated field has locations per element only.
    if (tree != nullptr && (index >= 0 || !field->is_repeated())) {
      const auto location = tree->GetLocation(field, index);
      if (location.line >= 0) {
        out << ":" << (location.line + 1) << ":" << (location.column + 1);
        located = true;
      }
    }
    out << ": field '" << path << "': " << what;
    // Parsed from a file but not set there: the .proto default itself is out of range.
    if (!located && tree_ != nullptr) out << " (default value)";
    throw ConfigError(out.str());
  }

  std::string source_;
  const TextFormat::ParseInfoTree* tree_;
};

}  // namespace

void ParseText(const std::string& text, const std::string& source_name, Message* options) {
  TextFormat::Parser parser;
  CollectingErrorPrinter errors(source_name);
  TextFormat::ParseInfoTree tree;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&tree);
  if (!parser.MergeFromString(text, options)) {
    throw ConfigError(errors.text().empty() ? source_name + ": cannot parse options" : errors.text());
  }
  Validator(source_name, &tree).Check(*options, "", &tree);
}

void LoadTextFile(const std::string& path, Message* options) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open options file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read options file");
  ParseText(buffer.str(), path, options);
}

void Validate(const Message& options, const std::string& source_name) {
  Validator(source_name, nullptr).Check(options, "", nullptr);
}

std::string ToText(const Message& options, bool with_defaults) {
  if (!with_defaults) {
    std::string out;
    TextFormat::PrintToString(options, &out);
    return out;
  }
  // Fill every unset field with its default so the printout documents the effective values.
  std::unique_ptr<Message> filled(options.New());
  filled->CopyFrom(options);
  std::function<void(Message*)> fill = [&fill](Message* m) {
    const auto* d = m->GetDescriptor();
    const Reflection* r = m->GetReflection();
    for (int i = 0; i < d->field_count(); ++i) {
      const FieldDescriptor* f = d->field(i);
      if (f->is_repeated()) continue;
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
        fill(r->MutableMessage(m, f));
        continue;
      }
      if (r->HasField(*m, f)) continue;
      switch (f->cpp_type()) {
        case FieldDescriptor::CPPTYPE_INT32: r->SetInt32(m, f, f->default_value_int32()); break;
        case FieldDescriptor::CPPTYPE_INT64: r->SetInt64(m, f, f->default_value_int64()); break;
        case FieldDescriptor::CPPTYPE_UINT32: r->SetUInt32(m, f, f->default_value_uint32()); break;
        case FieldDescriptor::CPPTYPE_UINT64: r->SetUInt64(m, f, f->default_value_uint64()); break;
        case FieldDescriptor::CPPTYPE_FLOAT: r->SetFloat(m, f, f->default_value_float()); break;
        case FieldDescriptor::CPPTYPE_DOUBLE: r->SetDouble(m, f, f->default_value_double()); break;
        case FieldDescriptor::CPPTYPE_BOOL: r->SetBool(m, f, f->default_value_bool()); break;
        case FieldDescriptor::CPPTYPE_STRING: r->SetString(m, f, f->default_value_string()); break;
        case FieldDescriptor::CPPTYPE_ENUM: r->SetEnum(m, f, f->default_value_enum()); break;
        default: break;
      }
    }
  };
  fill(filled.get());
  std::string out;
  TextFormat::PrintToString(*filled, &out);
  return out;
}

}  // namespace config
}  // namespace terrain
