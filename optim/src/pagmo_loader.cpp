// Loads libspm_pagmo.so on first use (pagmo_module.hpp).
#include <dlfcn.h>
#include <unistd.h>

#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "pagmo_module.hpp"

namespace spm::optim::detail {

namespace {

/// Where the module may be: where the build put it (SPM_PAGMO_MODULE, an absolute path), then
/// beside the running program and in ../lib of its folder (a copied or installed tool).
std::vector<std::string> module_paths() {
  std::vector<std::string> paths{SPM_PAGMO_MODULE};
  const std::string name = std::filesystem::path(SPM_PAGMO_MODULE).filename().string();
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    paths.push_back((exe.parent_path() / name).string());
    paths.push_back((exe.parent_path().parent_path() / "lib" / name).string());
  }
  return paths;
}

const PagmoApi* load() {
  std::string why;
  for (const std::string& path : module_paths()) {
    if (::access(path.c_str(), F_OK) != 0) {
      why += "\n  " + path + ": no such file";
      continue;
    }
    void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* e = ::dlerror();
      why += "\n  " + path + ": " + (e ? e : "dlopen failed");
      continue;
    }
    using Entry = const PagmoApi* (*)();
    void* sym = ::dlsym(h, kPagmoApiSymbol);
    const PagmoApi* api = sym ? reinterpret_cast<Entry>(sym)() : nullptr;
    if (!api || api->version != kPagmoApiVersion) {
      why += "\n  " + path + ": not a module of this spmopt (no " + kPagmoApiSymbol +
             " of version " + std::to_string(kPagmoApiVersion) + ")";
      ::dlclose(h);
      continue;
    }
    return api;  // never unloaded: pagmo's static data lives until the process ends
  }
  throw std::runtime_error("cannot load spmopt's pagmo module (NSGA-II, hypervolume):" + why);
}

}  // namespace

const PagmoApi& pagmo_api() {
  // A failed load is retried by the next call (std::call_once does not keep an exception).
  static std::mutex m;
  static const PagmoApi* api = nullptr;
  std::lock_guard<std::mutex> l(m);
  if (!api) api = load();
  return *api;
}

}  // namespace spm::optim::detail
