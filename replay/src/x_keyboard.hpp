#pragma once
// The X server's keyboard for the HighGUI windows (private to the replay module), through a second X connection of
// our own (libX11 loaded at run time, so the build needs no X11 link):
// - every key press into a window: HighGUI's waitKey keeps only the last key of the events one call processes (a
//   burst typed while a frame renders arrives as one key), and Qt takes the first Tab for its focus chain. Selecting
//   KeyPress on the window from this connection gives each press, in order, with its character (XLookupString: the
//   keyboard layout and Shift apply);
// - the keys held now (XQueryKeymap: true key-up, as xdotool keydown / keyup).
// Not available without an X display (e.g. Wayland without XWayland); the callers then fall back to HighGUI.
#include <memory>
#include <string>
#include <vector>

namespace eti::render {
class XKeyboard {
 public:
  XKeyboard();
  ~XKeyboard();
  XKeyboard(const XKeyboard&) = delete;
  XKeyboard& operator=(const XKeyboard&) = delete;
  /// True when libX11 loaded and the display opened.
  bool available() const;
  /// Selects key presses on this process's windows named `title` (found by walking the window tree); true once one
  /// is selected (from then on every press into it is queued). Cheap to call again until it succeeds.
  bool attach(const std::string& title);
  bool attached() const;
  /// Every key pressed into the attached windows since the last call, in order: ASCII (Enter 13, Tab 9, Esc 27,
  /// Backspace 8, Delete 127) or the kKey* codes of eti/replay/replay_viewer.hpp for arrows, Home and End; other
  /// keys (Shift, F1, ...) are left out.
  std::vector<int> pressed();
  /// The keys held now (lowercase letters and ' ').
  std::vector<int> held() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A key code of HighGUI's waitKeyEx (Qt or GTK) as the codes above; -1 for keys left out.
int key_of_highgui(int key);

/// Every key HighGUI has queued now, waiting at most `wait_ms` (>= 1) for the first (waitKeyEx until it has none;
/// each call of it processes all pending window events, so it still gives at most one key per call).
std::vector<int> drain_highgui_keys(int wait_ms);
}  // namespace eti::render
