"""The shared "ask for a file, load it, report the error" helper on a stand-in window."""

from app.dialogs.file_prompt import open_and_load


class Window:
    def __init__(self):
        self.informed, self.messages = [], []

    def inform(self, title, text):
        self.informed.append((title, text))

    def show_message(self, text):
        self.messages.append(text)


def broken(path):
    raise ValueError("line 3: not a number")


def test_a_file_that_loads_is_returned_with_its_path():
    w = Window()
    assert open_and_load(w, lambda p: p.upper(), path="a.json", caption="c", file_filter="f",
                         error_title="Cannot") == ("a.json", "A.JSON")
    assert not w.informed and not w.messages


def test_an_unreadable_file_is_reported_naming_it():
    w = Window()
    assert open_and_load(w, broken, path="a.json", caption="c", file_filter="f", error_title="Cannot load",
                         status="profile") is None
    assert w.informed == [("Cannot load", "a.json:\nline 3: not a number")]
    assert w.messages == ["profile not loaded: line 3: not a number"]


def test_a_loader_that_names_the_file_itself():
    w = Window()
    assert open_and_load(w, broken, path="a.json", caption="c", file_filter="f", error_title="Cannot",
                         name_file=False) is None
    assert w.informed == [("Cannot", "line 3: not a number")] and not w.messages
