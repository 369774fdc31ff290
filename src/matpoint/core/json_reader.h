#pragma once
/// Reading JSON input with JSON-pointer errors and unknown-key detection.
///
/// A JsonReader views one JSON object of one file. Every key read is recorded; finish() throws for
/// any key left unread, so a misspelled key is an error instead of being silently ignored. Every
/// error is one line: "file: /json/pointer: what is wrong".
#include <nlohmann/json.hpp>

#include <initializer_list>
#include <set>
#include <string>
#include <vector>

#include "matpoint/core/errors.h"
#include "matpoint/core/settings.h"

namespace matpoint {

class JsonReader {
public:
    /// j must outlive the reader. pointer is the JSON pointer of j inside file ("" for the root).
    JsonReader(const nlohmann::json& j, std::string file, std::string pointer = "");

    const std::string& file() const { return m_file; }
    const std::string& pointer() const { return m_pointer; }
    std::string pointer_of(const std::string& key) const { return m_pointer + "/" + key; }
    const nlohmann::json& json() const { return *m_json; }

    bool has(const std::string& key) const;
    /// The raw value (marks the key as read).
    const nlohmann::json& at(const std::string& key);

    JsonReader object(const std::string& key);
    /// Readers over the elements of an array of objects.
    std::vector<JsonReader> object_array(const std::string& key);

    double number(const std::string& key);
    double number_or(const std::string& key, double fallback);
    /// number(key) > 0 (or >= 0 with allow_zero).
    double positive(const std::string& key, bool allow_zero = false);
    double positive_or(const std::string& key, double fallback, bool allow_zero = false);
    int integer(const std::string& key);
    int integer_or(const std::string& key, int fallback);
    bool boolean_or(const std::string& key, bool fallback);
    std::string string(const std::string& key);
    std::string string_or(const std::string& key, const std::string& fallback);
    /// One of choices; the error lists them.
    std::string choice(const std::string& key, std::initializer_list<const char*> choices, const char* fallback);
    /// One of the names of a table (core/settings.h), as its value; `fallback` where the key is absent
    /// (none: required).
    template <class E, std::size_t N>
    E choice(const std::string& key, const NameTable<E, N>& table, std::optional<E> fallback) {
        const std::string v = fallback ? string_or(key, name_of(table, *fallback)) : string(key);
        if (const std::optional<E> e = value_of(table, v)) return *e;
        std::string known;
        for (const std::string& n : names_of(table)) known += (known.empty() ? "" : ", ") + n;
        fail(key, "unknown value \"" + v + "\" (known: " + known + ")");
    }
    /// An array of exactly n numbers.
    std::vector<double> numbers(const std::string& key, std::size_t n);

    /// Marks an optional key as known without reading it.
    void allow(const std::string& key) { m_read.insert(key); }

    /// Throws for every key of the object that was never read.
    void finish() const;

    /// Error at this object, or at one of its keys.
    [[noreturn]] void fail(const std::string& message) const;
    [[noreturn]] void fail(const std::string& key, const std::string& message) const;

private:
    const nlohmann::json& required(const std::string& key);

    const nlohmann::json* m_json;
    std::string m_file;
    std::string m_pointer;
    std::set<std::string> m_read;
};

/// Escapes a key for use in a JSON pointer (~ -> ~0, / -> ~1).
std::string json_pointer_escape(const std::string& key);

}  // namespace matpoint
