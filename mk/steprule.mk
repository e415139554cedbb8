# The normalised-step fixtures (test/ref/gen_steprule.py) differentiate the small
# MDM twin that gen_mdm.py writes, as the guidance fixtures do.
$(FIXDIR)/steprule/.stamp: $(FIXDIR)/mdm/.stamp
