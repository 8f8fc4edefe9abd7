"""Run options in Python, named and defaulted by the contract (`inhand contract --json`):
no flag is typed here."""


class RunOptions:
    """Run options as attributes named as the contract's flags (`--pos-noise`: `pos_noise`);
    a value left None is the contract's default."""

    def __init__(self, contract, **values):
        self._options = contract["run_options"]
        for option in self._options:
            setattr(self, attribute(option["flag"]), option["default"])
        for name, value in values.items():
            if value is not None:
                setattr(self, name, value)

    @classmethod
    def given(cls, contract, **values):
        """Only the options given (not None), as the launcher spells them."""
        return [a for a in cls(contract, **values).argv() if attribute(a.split("=", 1)[0]) in values
                and values[attribute(a.split("=", 1)[0])] is not None]

    def argv(self):
        """Every option with a value, as the launcher spells them (`--flag=value`)."""
        argv = []
        for option in self._options:
            value = getattr(self, attribute(option["flag"]))
            if option["takes_value"] and value is not None:
                argv.append(f"{option['flag']}={value}")
            elif not option["takes_value"] and value is True:
                argv.append(option["flag"])
        return argv


def attribute(flag):
    """The attribute of a run option's flag: `--pos-noise` is `pos_noise`."""
    return flag.lstrip("-").replace("-", "_")
