// A module with no sources yet still builds as a library.
namespace eti::detail {
[[maybe_unused]] static const int empty_module_marker = 0;
}
