# Test-only Klipper extra for integrations/klipper/tests/test_gcz_sdcard.py
# (never install it on a printer). It records what virtual_sdcard dispatches:
# for every line run from the file, virtual_sdcard's file_position before it
# and the line's bytes; every console response; and, when an SD print
# stops, virtual_sdcard's get_status(). It writes them as JSON to `output`
# each time a print stops, so the test knows when to end batch mode.
import json, logging


class GczTestRecorder:
    def __init__(self, config):
        self.printer = config.get_printer()
        self.output = config.get("output")
        self.reactor = self.printer.get_reactor()
        self.gcode = self.printer.lookup_object("gcode")
        self.vsd = self.printer.load_object(config, "virtual_sdcard")
        self.lines = []
        self.responses = []
        self.stops = 0
        self.was_active = False
        self.gcode.register_output_handler(self.responses.append)
        real_run_script = self.gcode.run_script

        def run_script(script):
            if self.vsd.is_cmd_from_sd():
                f = self.vsd.current_file
                # gcz_sdcard's view is latin-1 (one char per byte); a
                # plain file is opened by Klipper as UTF-8 text.
                enc = "latin-1" if type(f).__name__ == "GczTextFile" \
                    else "utf-8"
                self.lines.append([self.vsd.file_position,
                                   script.encode(enc).decode("latin-1")])
            return real_run_script(script)
        self.gcode.run_script = run_script
        self.printer.register_event_handler("klippy:ready", self._ready)

    def _ready(self):
        self.reactor.register_timer(self._poll, self.reactor.NOW)

    def _poll(self, eventtime):
        active = self.vsd.is_active()
        if self.was_active and not active:
            self.stops += 1
            status = self.vsd.get_status(eventtime)
            # klippy's peak resident memory so far (KiB), for the README.
            with open("/proc/self/status") as st:
                hwm = [int(l.split()[1]) for l in st
                       if l.startswith("VmHWM:")][0]
            with open(self.output + ".tmp", "w") as f:
                json.dump({"lines": self.lines, "responses": self.responses,
                           "status": status, "stops": self.stops,
                           "vmhwm_kib": hwm}, f)
            import os
            os.replace(self.output + ".tmp", self.output)
            logging.info("gcz_test_recorder: print stopped, %d lines",
                         len(self.lines))
        self.was_active = active
        return eventtime + 0.02


def load_config(config):
    return GczTestRecorder(config)
