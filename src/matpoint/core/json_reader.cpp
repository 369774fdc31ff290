#include "matpoint/core/json_reader.h"

#include <cmath>

namespace matpoint {

namespace {
const char* type_name(const nlohmann::json& j) { return j.type_name(); }
}  // namespace

std::string json_pointer_escape(const std::string& key) {
    std::string out;
    for (char c : key) {
        if (c == '~')
            out += "~0";
        else if (c == '/')
            out += "~1";
        else
            out += c;
    }
    return out;
}

JsonReader::JsonReader(const nlohmann::json& j, std::string file, std::string pointer)
    : m_json(&j), m_file(std::move(file)), m_pointer(std::move(pointer)) {
    if (!j.is_object()) fail(std::string("expected an object, got ") + type_name(j));
}

void JsonReader::fail(const std::string& message) const {
    throw InputError(m_file + ": " + (m_pointer.empty() ? "/" : m_pointer) + ": " + message);
}

void JsonReader::fail(const std::string& key, const std::string& message) const {
    throw InputError(m_file + ": " + pointer_of(json_pointer_escape(key)) + ": " + message);
}

bool JsonReader::has(const std::string& key) const { return m_json->contains(key); }

const nlohmann::json& JsonReader::required(const std::string& key) {
    m_read.insert(key);
    auto it = m_json->find(key);
    if (it == m_json->end()) fail(key, "missing required key");
    return *it;
}

const nlohmann::json& JsonReader::at(const std::string& key) { return required(key); }

JsonReader JsonReader::object(const std::string& key) {
    const nlohmann::json& j = required(key);
    if (!j.is_object()) fail(key, std::string("expected an object, got ") + type_name(j));
    return JsonReader(j, m_file, pointer_of(json_pointer_escape(key)));
}

std::vector<JsonReader> JsonReader::object_array(const std::string& key) {
    const nlohmann::json& j = required(key);
    if (!j.is_array()) fail(key, std::string("expected an array, got ") + type_name(j));
    std::vector<JsonReader> out;
    for (std::size_t i = 0; i < j.size(); ++i) {
        const std::string p = pointer_of(json_pointer_escape(key)) + "/" + std::to_string(i);
        if (!j[i].is_object())
            throw InputError(m_file + ": " + p + ": expected an object, got " + type_name(j[i]));
        out.emplace_back(j[i], m_file, p);
    }
    return out;
}

double JsonReader::number(const std::string& key) {
    const nlohmann::json& j = required(key);
    if (!j.is_number()) fail(key, std::string("expected a number, got ") + type_name(j) + " " + j.dump());
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(key, "expected a finite number, got " + j.dump());
    return v;
}

double JsonReader::number_or(const std::string& key, double fallback) {
    return has(key) ? number(key) : (m_read.insert(key), fallback);
}

double JsonReader::positive(const std::string& key, bool allow_zero) {
    const double v = number(key);
    if (allow_zero ? v < 0 : v <= 0)
        fail(key, std::string("expected a ") + (allow_zero ? "non-negative" : "positive") + " number, got " +
                      m_json->at(key).dump());
    return v;
}

double JsonReader::positive_or(const std::string& key, double fallback, bool allow_zero) {
    return has(key) ? positive(key, allow_zero) : (m_read.insert(key), fallback);
}

int JsonReader::integer(const std::string& key) {
    const nlohmann::json& j = required(key);
    if (!j.is_number_integer()) fail(key, std::string("expected an integer, got ") + type_name(j) + " " + j.dump());
    return j.get<int>();
}

int JsonReader::integer_or(const std::string& key, int fallback) {
    return has(key) ? integer(key) : (m_read.insert(key), fallback);
}

bool JsonReader::boolean_or(const std::string& key, bool fallback) {
    if (!has(key)) return m_read.insert(key), fallback;
    const nlohmann::json& j = required(key);
    if (!j.is_boolean()) fail(key, std::string("expected true or false, got ") + j.dump());
    return j.get<bool>();
}

std::string JsonReader::string(const std::string& key) {
    const nlohmann::json& j = required(key);
    if (!j.is_string()) fail(key, std::string("expected a string, got ") + type_name(j) + " " + j.dump());
    return j.get<std::string>();
}

std::string JsonReader::string_or(const std::string& key, const std::string& fallback) {
    return has(key) ? string(key) : (m_read.insert(key), fallback);
}

std::string JsonReader::choice(const std::string& key, std::initializer_list<const char*> choices,
                               const char* fallback) {
    const std::string v = fallback ? string_or(key, fallback) : string(key);
    std::string known;
    for (const char* c : choices) {
        if (v == c) return v;
        known += (known.empty() ? "" : ", ") + std::string(c);
    }
    fail(key, "unknown value \"" + v + "\" (known: " + known + ")");
}

std::vector<double> JsonReader::numbers(const std::string& key, std::size_t n) {
    const nlohmann::json& j = required(key);
    if (!j.is_array() || j.size() != n)
        fail(key, "expected an array of " + std::to_string(n) + " numbers, got " + j.dump());
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i) {
        if (!j[i].is_number() || !std::isfinite(j[i].get<double>()))
            fail(key, "expected an array of " + std::to_string(n) + " numbers, got " + j.dump());
        out.push_back(j[i].get<double>());
    }
    return out;
}

void JsonReader::finish() const {
    for (auto it = m_json->begin(); it != m_json->end(); ++it) {
        if (m_read.count(it.key())) continue;
        std::string known;
        for (const std::string& k : m_read) known += (known.empty() ? "" : ", ") + k;
        fail(it.key(), "unknown key \"" + it.key() + "\" (known here: " + known + ")");
    }
}

}  // namespace matpoint
