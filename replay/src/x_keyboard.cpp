// The X keyboard of the HighGUI windows (x_keyboard.hpp). Xlib's types are declared here as the X11 ABI fixes them
// (Display opaque, XID / Atom / KeySym / Time unsigned long, the XKeyEvent layout, XEvent 24 longs), so the build
// needs neither the X11 headers nor its library.
#include "x_keyboard.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <opencv2/highgui.hpp>
#include <utility>

#include "eti/replay/replay_viewer.hpp"
#include "shared_library.hpp"

namespace eti::render {
namespace {
using XID = unsigned long;
struct KeyEvent {  // XKeyEvent
  int type;
  unsigned long serial;
  int send_event;
  void* display;
  XID window, root, subwindow;
  unsigned long time;
  int x, y, x_root, y_root;
  unsigned int state, keycode;
  int same_screen;
};
union Event {  // XEvent
  int type;
  KeyEvent key;
  long pad[24];
};
constexpr int kKeyPress = 2;
constexpr long kKeyPressMask = 1L << 0;
constexpr XID kCardinal = 6;  // XA_CARDINAL
using ErrorHandler = int (*)(void*, void*);

int ignore_errors(void*, void*) { return 0; }

// Keys without a character: Enter, Tab, Esc, Backspace, Delete, the arrows, Home and End (main and keypad).
int special_key(unsigned long keysym) {
  switch (keysym) {
    case 0xff0d:
    case 0xff8d:
      return 13;
    case 0xff09:
    case 0xfe20:
      return 9;
    case 0xff1b:
      return 27;
    case 0xff08:
      return 8;
    case 0xffff:
    case 0xff9f:
      return 127;
    case 0xff51:
    case 0xff96:
      return kKeyLeft;
    case 0xff53:
    case 0xff98:
      return kKeyRight;
    case 0xff50:
    case 0xff95:
      return kKeyHome;
    case 0xff57:
    case 0xff9c:
      return kKeyEnd;
    default:
      return -1;
  }
}
}  // namespace

struct XKeyboard::Impl {
  SharedLibrary library{"libX11.so.6"};
  void* (*open)(const char*) = nullptr;
  int (*close)(void*) = nullptr;
  int (*query_keymap)(void*, char*) = nullptr;
  unsigned char (*to_keycode)(void*, unsigned long) = nullptr;
  XID (*root_window)(void*) = nullptr;
  int (*query_tree)(void*, XID, XID*, XID*, XID**, unsigned*) = nullptr;
  int (*fetch_name)(void*, XID, char**) = nullptr;
  int (*free)(void*) = nullptr;
  int (*select_input)(void*, XID, long) = nullptr;
  int (*pending)(void*) = nullptr;
  int (*next_event)(void*, Event*) = nullptr;
  int (*lookup_string)(KeyEvent*, char*, int, unsigned long*, void*) = nullptr;
  int (*sync)(void*, int) = nullptr;
  XID (*intern_atom)(void*, const char*, int) = nullptr;
  int (*get_property)(void*, XID, XID, long, long, int, XID, XID*, int*, unsigned long*, unsigned long*,
                      unsigned char**) = nullptr;
  ErrorHandler (*set_error_handler)(ErrorHandler) = nullptr;
  void* display = nullptr;
  std::vector<std::pair<int, unsigned char>> held_codes;
  std::vector<XID> windows;

  bool load() {
    if (!library.loaded()) return false;
    auto get = [&](auto& function, const char* name) {
      function = library.symbol<std::remove_reference_t<decltype(function)>>(name);
      return function != nullptr;
    };
    return get(open, "XOpenDisplay") && get(close, "XCloseDisplay") && get(query_keymap, "XQueryKeymap") &&
           get(to_keycode, "XKeysymToKeycode") && get(root_window, "XDefaultRootWindow") &&
           get(query_tree, "XQueryTree") && get(fetch_name, "XFetchName") && get(free, "XFree") &&
           get(select_input, "XSelectInput") && get(pending, "XPending") && get(next_event, "XNextEvent") &&
           get(lookup_string, "XLookupString") && get(sync, "XSync") && get(intern_atom, "XInternAtom") &&
           get(get_property, "XGetWindowProperty") && get(set_error_handler, "XSetErrorHandler");
  }

  // The window's _NET_WM_PID, -1 when it has none.
  long window_pid(XID window) {
    XID type = 0;
    int format = 0;
    unsigned long count = 0, after = 0;
    unsigned char* data = nullptr;
    long pid = -1;
    if (get_property(display, window, intern_atom(display, "_NET_WM_PID", 0), 0, 1, 0, kCardinal, &type, &format,
                     &count, &after, &data) == 0 &&
        data != nullptr && format == 32 && count == 1)
      std::memcpy(&pid, data, sizeof pid);  // format 32 comes as longs
    if (data != nullptr) free(data);
    return pid;
  }

  void find(XID window, const std::string& title, int depth, std::vector<XID>& out) {
    char* name = nullptr;
    if (fetch_name(display, window, &name) != 0 && name != nullptr) {
      const long pid = title == name ? window_pid(window) : 0;
      if (title == name && (pid < 0 || pid == static_cast<long>(::getpid()))) out.push_back(window);
      free(name);
    }
    if (depth == 0) return;
    XID root = 0, parent = 0, *children = nullptr;
    unsigned count = 0;
    if (query_tree(display, window, &root, &parent, &children, &count) == 0) return;
    const std::vector<XID> kids(children, children + count);
    if (children != nullptr) free(children);
    for (XID child : kids) find(child, title, depth - 1, out);
  }
};

int key_of_highgui(int key) {
  switch (key) {  // Qt's key codes
    case 0x1000004:
    case 0x1000005:
      return 13;
    case 0x1000000:
      return 27;
    case 0x1000001:
      return 9;
    case 0x1000003:
      return 8;
    case 0x1000007:
      return 127;
    case 0x1000012:
      return kKeyLeft;
    case 0x1000014:
      return kKeyRight;
    case 0x1000010:
      return kKeyHome;
    case 0x1000011:
      return kKeyEnd;
    default:
      break;
  }
  if (const int special = special_key(static_cast<unsigned long>(key)); special >= 0) return special;  // GTK: keysyms
  if (key > 0xff) return -1;
  return key & 0xff;
}

std::vector<int> drain_highgui_keys(int wait_ms) {
  std::vector<int> keys;
  for (int key = cv::waitKeyEx(std::max(1, wait_ms)); key >= 0; key = cv::waitKeyEx(1))
    if (const int code = key_of_highgui(key); code >= 0) keys.push_back(code);
  return keys;
}

XKeyboard::XKeyboard() : impl_(std::make_unique<Impl>()) {
  Impl& x = *impl_;
  if (!x.load()) return;
  x.display = x.open(nullptr);
  if (x.display == nullptr) return;
  // Keysyms of lowercase Latin letters and the space bar are their ASCII codes.
  for (int key = 'a'; key <= 'z'; ++key) x.held_codes.push_back({key, x.to_keycode(x.display, key)});
  x.held_codes.push_back({' ', x.to_keycode(x.display, 0x20)});
}

XKeyboard::~XKeyboard() {
  if (impl_->display != nullptr) impl_->close(impl_->display);
}

bool XKeyboard::available() const { return impl_->display != nullptr; }
bool XKeyboard::attached() const { return !impl_->windows.empty(); }

bool XKeyboard::attach(const std::string& title) {
  Impl& x = *impl_;
  if (x.display == nullptr) return false;
  if (!x.windows.empty()) return true;
  // A window may go away while the tree is walked: its BadWindow errors are ignored (Xlib's default handler exits).
  const ErrorHandler previous = x.set_error_handler(&ignore_errors);
  std::vector<XID> found;
  x.find(x.root_window(x.display), title, 3, found);
  for (XID window : found) x.select_input(x.display, window, kKeyPressMask);
  x.sync(x.display, 0);
  x.set_error_handler(previous);
  x.windows = found;
  return !found.empty();
}

std::vector<int> XKeyboard::pressed() {
  Impl& x = *impl_;
  std::vector<int> keys;
  if (x.display == nullptr) return keys;
  while (x.pending(x.display) > 0) {
    Event event{};
    x.next_event(x.display, &event);
    if (event.type != kKeyPress) continue;
    std::array<char, 8> text{};
    unsigned long keysym = 0;
    const int length = x.lookup_string(&event.key, text.data(), static_cast<int>(text.size()), &keysym, nullptr);
    if (const int special = special_key(keysym); special >= 0)
      keys.push_back(special);
    else if (length == 1 && static_cast<unsigned char>(text[0]) >= 32 && static_cast<unsigned char>(text[0]) < 127)
      keys.push_back(text[0]);
  }
  return keys;
}

std::vector<int> XKeyboard::held() const {
  const Impl& x = *impl_;
  std::vector<int> out;
  if (x.display == nullptr) return out;
  std::array<char, 32> bits{};
  x.query_keymap(x.display, bits.data());
  for (const auto& [key, code] : x.held_codes)
    if (code != 0 && (static_cast<unsigned char>(bits[code / 8]) >> (code % 8)) & 1) out.push_back(key);
  return out;
}
}  // namespace eti::render
