#pragma once
/// Small RAII and error helpers over the HDF5 C API, shared by the io writers and readers (every
/// failure becomes an IoError naming the file and what failed).
#include <hdf5.h>

#include <string>
#include <vector>

#include "matpoint/core/errors.h"

namespace matpoint::h5 {

/// Closes an HDF5 handle on scope exit.
struct H5Handle {
    hid_t id;
    herr_t (*close)(hid_t);
    H5Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
    ~H5Handle() {
        if (id >= 0) close(id);
    }
    H5Handle(const H5Handle&) = delete;
    H5Handle& operator=(const H5Handle&) = delete;
    operator hid_t() const { return id; }
};

inline void check(herr_t status, const std::string& what) {
    if (status < 0) throw IoError(what);
}

inline void write_string_attribute(hid_t obj, const char* name, const std::string& value, const std::string& where) {
    H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    check(H5Tset_size(type, value.size() + 1), where);
    H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Handle attr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (attr < 0) throw IoError(where + ": cannot create attribute " + name);
    check(H5Awrite(attr, type, value.c_str()), where + ": cannot write attribute " + name);
}

template <class V>
void write_scalar_attribute(hid_t obj, const char* name, hid_t type, V value, const std::string& where) {
    H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Handle attr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (attr < 0) throw IoError(where + ": cannot create attribute " + name);
    check(H5Awrite(attr, type, &value), where + ": cannot write attribute " + name);
}

inline void write_dataset(hid_t group, const char* name, hid_t type, const void* data, hsize_t rows, hsize_t cols,
                   const std::string& where) {
    const hsize_t dims[2] = {rows, cols};
    H5Handle space(H5Screate_simple(cols ? 2 : 1, dims, nullptr), H5Sclose);
    H5Handle ds(H5Dcreate2(group, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    if (ds < 0) throw IoError(where + ": cannot create dataset " + name);
    if (rows > 0) check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where + ": cannot write " + name);
}

/// Number of values in a dataset.
inline std::size_t dataset_size(hid_t group, const char* name, const std::string& where) {
    H5Handle ds(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose);
    if (ds < 0) throw IoError(where + ": no dataset " + name);
    H5Handle space(H5Dget_space(ds), H5Sclose);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    if (n < 0) throw IoError(where + ": dataset " + std::string(name) + " is unreadable");
    return std::size_t(n);
}

/// Reads a dataset of exactly `count` elements of `type` into data.
inline void read_dataset_into(hid_t group, const char* name, hid_t type, void* data, std::size_t count,
                              const std::string& where) {
    H5Handle ds(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose);
    if (ds < 0) throw IoError(where + ": no dataset " + name);
    H5Handle space(H5Dget_space(ds), H5Sclose);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    if (n < 0 || std::size_t(n) != count)
        throw IoError(where + ": dataset " + std::string(name) + " holds " + std::to_string(n) + " values, expected " +
                      std::to_string(count));
    if (count) check(H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where + ": cannot read " + name);
}

template <class V>
std::vector<V> read_dataset(hid_t group, const char* name, hid_t type, std::size_t count, const std::string& where) {
    std::vector<V> out(count);
    read_dataset_into(group, name, type, out.data(), count, where);
    return out;
}

template <class V>
V read_scalar_attribute(hid_t obj, const char* name, hid_t type, const std::string& where) {
    H5Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
    if (attr < 0) throw IoError(where + ": no attribute " + name);
    V value{};
    check(H5Aread(attr, type, &value), where + ": cannot read attribute " + name);
    return value;
}

inline std::string read_string_attribute(hid_t obj, const char* name, const std::string& where) {
    H5Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
    if (attr < 0) throw IoError(where + ": no attribute " + name);
    H5Handle type(H5Aget_type(attr), H5Tclose);
    const std::size_t size = H5Tget_size(type);
    if (H5Tis_variable_str(type) > 0 || size == 0 || size > (1u << 24)) throw IoError(where + ": bad attribute " + name);
    std::string value(size, '\0');
    check(H5Aread(attr, type, value.data()), where + ": cannot read attribute " + name);
    value.resize(value.find('\0') == std::string::npos ? size : value.find('\0'));
    return value;
}

/// A 1D attribute of variable-length strings (names).
inline void write_string_array_attribute(hid_t obj, const char* name, const std::vector<std::string>& values,
                                         const std::string& where) {
    H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    check(H5Tset_size(type, H5T_VARIABLE), where);
    const hsize_t n = values.size();
    H5Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
    H5Handle attr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (attr < 0) throw IoError(where + ": cannot create attribute " + name);
    std::vector<const char*> ptrs;
    for (const auto& v : values) ptrs.push_back(v.c_str());
    check(H5Awrite(attr, type, ptrs.data()), where + ": cannot write attribute " + name);
}

/// Reads an attribute written by write_string_array_attribute; empty when it is absent.
inline std::vector<std::string> read_string_array_attribute(hid_t obj, const char* name, const std::string& where) {
    std::vector<std::string> out;
    if (H5Aexists(obj, name) <= 0) return out;
    H5Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
    if (attr < 0) throw IoError(where + ": cannot open attribute " + name);
    H5Handle space(H5Aget_space(attr), H5Sclose);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    if (n < 0 || n > (1 << 24)) throw IoError(where + ": bad attribute " + name);
    H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    check(H5Tset_size(type, H5T_VARIABLE), where);
    std::vector<char*> ptrs(std::size_t(n), nullptr);
    if (n > 0) {
        check(H5Aread(attr, type, ptrs.data()), where + ": cannot read attribute " + name);
        for (char* s : ptrs) out.emplace_back(s ? s : "");
        H5Dvlen_reclaim(type, space, H5P_DEFAULT, ptrs.data());
    }
    return out;
}

}  // namespace matpoint::h5
